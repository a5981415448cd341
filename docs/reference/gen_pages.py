"""Build-time generator of the API reference (mkdocs-gen-files): one page per layer, one section per module.

Run by ``mkdocs build`` (mkdocs.yml), never imported by the package. The layers and their
order are those of tests/package/test_layers.py; every module of the installed package
gets its section, so a new module is documented without an edit here.
"""

from __future__ import annotations

import importlib.util
import pkgutil
from pathlib import Path

import mkdocs_gen_files

#: (package, title, what the layer does), lowest layer first.
LAYERS = (
    ("core", "core", "declared values, units, files, resources: what every layer below the physics shares"),
    ("physics", "physics", "the paper's equations and muscle laws, without MuJoCo"),
    ("plant", "plant", "the MuJoCo twin: model, callbacks, valves, sensors, faults, patient"),
    ("tasks", "tasks", "references: sine, step, chirp, the measured gait"),
    ("controllers", "controllers", "the two 100 Hz controllers of the paper and their parts"),
    ("sim", "sim", "scenarios, the closed loop, the safety supervisor"),
    ("analysis", "analysis", "metrics, targets, claims, reports and figures"),
    ("video", "video", "offscreen rendering and the overlay"),
    ("experiments", "experiments", "the paper's experiments, fault set and sweeps"),
    ("identification", "identification", "the PMA bench and device identification"),
    ("envs", "envs", "dm_env and Gymnasium environments"),
    ("bench", "bench", "speed and soak benchmarks"),
    ("bridge", "bridge", "the UDP bridge for an external controller"),
)


def modules(package: str) -> list[str]:
    """Every module of `package` (the installed one), sub-packages' modules included, sorted."""
    spec = importlib.util.find_spec(package)
    assert spec is not None and spec.submodule_search_locations, package
    found = []
    for info in pkgutil.walk_packages(spec.submodule_search_locations, prefix=f"{package}."):
        if not info.ispkg:
            found.append(info.name)
    return sorted(found)


summary = ["* [Overview](index.md)"]
overview = ["# API reference", "", "The package's layers, lowest first; a layer imports only from those above it "
            "in this list (tests/package/test_layers.py).", "", "| layer | what it does |", "|---|---|"]
for name, title, what in LAYERS:
    package = f"hurex_mj.{name}"
    page = Path(f"{name}.md")
    lines = [f"# {title}", "", f"{what[0].upper()}{what[1:]}.", ""]
    for module in modules(package):
        lines += [f"::: {module}", "    options:", "      heading_level: 2", ""]
    with mkdocs_gen_files.open(Path("reference") / page, "w") as out:
        out.write("\n".join(lines))
    summary.append(f"* [{title}]({page})")
    overview.append(f"| [{title}]({page}) | {what} |")
with mkdocs_gen_files.open("reference/index.md", "w") as out:
    out.write("\n".join(overview) + "\n")
with mkdocs_gen_files.open("reference/SUMMARY.md", "w") as out:
    out.write("\n".join(summary) + "\n")
