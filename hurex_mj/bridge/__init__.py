"""Layer 8, bridge: the twin as a plant for an external controller over UDP (``hurex-mj serve`` / ``drive``).

| module | job |
|---|---|
| :mod:`~hurex_mj.bridge.wire` | the datagrams' layouts, packing and parsing |
| :mod:`~hurex_mj.bridge.settings` | the bridge's declared settings (address, clock, deadlines) |
| :mod:`~hurex_mj.bridge.endpoint` | the server's socket: handshake, send, receive with a deadline, counts |
| :mod:`~hurex_mj.bridge.remote` | the remote controller: one tick's exchange as a controller's ``step`` |
| :mod:`~hurex_mj.bridge.serve` | one served run of a scenario and its files |
| :mod:`~hurex_mj.bridge.client` | the client class for a user's own controller |
| :mod:`~hurex_mj.bridge.drive` | a shipped controller as the client |
"""
