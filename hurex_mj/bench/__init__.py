"""Benchmarks that print figures: the twin's speed (``hurex-mj bench``) and the soak (``hurex-mj soak``)."""
