"""PhysicallyImpossibleState: the error a twin raises when its state leaves what the device can do."""

from __future__ import annotations


class PhysicallyImpossibleState(RuntimeError):
    """The simulated state left what the device can physically do.

    ``time`` is the simulated time (s); ``scenario`` and ``controller`` are set when a run
    of a scenario hit it, ``partial_output`` when a partial result (a video up to that
    moment) was kept.
    """

    def __init__(self, message: str, *, time: float | None = None, scenario: str | None = None,
                 controller: str | None = None, partial_output: str | None = None, reason: str | None = None,
                 partial_what: str = "video") -> None:
        super().__init__(message)
        self.time = time
        self.scenario = scenario
        self.controller = controller
        self.partial_output = partial_output
        self.reason = reason if reason is not None else message
        self._what = partial_what

    def _with(self, **changes) -> "PhysicallyImpossibleState":
        """A copy with some fields changed, its message built from the fields."""
        fields = {"time": self.time, "scenario": self.scenario, "controller": self.controller,
                  "partial_output": self.partial_output, "reason": self.reason, "partial_what": self._what,
                  **changes}
        message = fields["reason"]
        if fields["scenario"] is not None:
            message = (f"scenario {fields['scenario']!r}, controller {fields['controller']!r}, "
                       f"t = {fields['time']:.3f} s: {message}")
        if "partial_output" in changes:
            what = fields["partial_what"]
            message += (f" (the {what} up to that moment is in {fields['partial_output']})" if fields["partial_output"]
                        else f" (no {what} frame was kept)")
        return PhysicallyImpossibleState(message, **fields)

    def during(self, scenario: str, controller: str, time: float) -> "PhysicallyImpossibleState":
        """The same state, named with the scenario, the controller and the time."""
        return self._with(scenario=scenario, controller=controller, time=time)

    def kept(self, partial_output: str | None, what: str = "video") -> "PhysicallyImpossibleState":
        """The same state, saying where the partial `what` up to it is (None: none was kept)."""
        return self._with(partial_output=partial_output, partial_what=what)
