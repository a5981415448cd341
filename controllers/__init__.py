"""Controllers for the HuREx knee twin, installed as ``hurex_mj.controllers``."""
