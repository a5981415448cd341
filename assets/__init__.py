"""Package data: the MJCF models, one folder per model (installed as hurex_mj.assets; no code)."""
