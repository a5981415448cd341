"""Package data: the shipped scenario files (installed as hurex_mj.scenarios; no code)."""
