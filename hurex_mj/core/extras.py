"""How to install an optional extra, said the same way in every message that needs one.

hurex-mj is installed from a checkout (it is not on the package index), so the extras are
named as pip reads them there: ``pip install ".[gym]"``.
"""

from __future__ import annotations

#: extra -> what it brings (pyproject.toml's [project.optional-dependencies]).
EXTRAS = {
    "gym": "Gymnasium, for the learning-agent environments",
    "sweep": "pyarrow and scipy, for sweeps' Parquet tables and designs",
    "ray": "Ray, for sweeps on a cluster",
    "video": "imageio-ffmpeg and pillow, for videos",
    "docs": "mkdocs-material and mkdocstrings, for the documentation site",
    "test": "the test tools, with Ray, Gymnasium, pyarrow and scipy for the tests of the extras",
}


def install_hint(extra: str) -> str:
    """``pip install ".[EXTRA]"`` from a checkout, and `make install`'s alternative."""
    if extra not in EXTRAS:
        raise ValueError(f"no extra {extra!r}; extras: {', '.join(EXTRAS)}")
    return f'pip install ".[{extra}]" in a hurex-mj checkout (or `make install` there, which installs every extra)'
