"""The callback bodies for a set of muscle laws: copies of :mod:`hurex_mj.plant.bodies` whose muscle seam calls the laws.

Why copies: a compiled function resolves the functions it calls when it is compiled, and
numba keeps one compilation per function object. So a set of laws gets its own module
object (:func:`bodies_for`): every function of the bodies copied with globals in which
the seam (``muscle_gain``, ``muscle_bias``, ``muscle_state_rates``) is generated source
that compares the twin's law code ``p[W.muscle]`` with each law's code (its position in
the set, the registry's order) and calls that law's function directly. Both backends run
such a copy: the Python backend calls it as it is, the native one compiles it (and the
entry points copied the same way, :func:`copy_functions`), so a law registered after the
package was written runs on both, and a compiled step does no more than a float compare
per law before the law's own arithmetic (no Python or numba runtime call per step).
"""

from __future__ import annotations

import functools
import linecache
import types
from typing import Any, Callable, Sequence

from hurex_mj.physics.muscle_laws import MuscleLaw
from hurex_mj.plant import bodies
from hurex_mj.plant import layout as L

_SEAM = '''
def muscle_gain(p, c, act, states):
    code = p[W_MUSCLE]
{gain}

def muscle_bias(p, c, act, states):
    code = p[W_MUSCLE]
    atmosphere = p[W_ATMOSPHERE]
{bias}

def muscle_state_rates(p, act, act_dot, states, contraction_rate):
    code = p[W_MUSCLE]
{rates}
'''


def _branches(count: int, call: str) -> str:
    """An if-chain over the law codes 0 .. count - 1 (the last one is the fall-through)."""
    lines = []
    for j in range(count - 1):
        lines += [f"    if code == {float(j)!r}:", f"        return {call.format(j=j)}"]
    lines.append(f"    return {call.format(j=count - 1)}")
    return "\n".join(lines)


def seam_source(count: int) -> str:
    """The muscle seam's source for `count` laws (law j's functions are ``gain_j``, ``bias_j``, ``rates_j``)."""
    return _SEAM.format(gain=_branches(count, "gain_{j}(p, K, c, act, states)"),
                        bias=_branches(count, "bias_{j}(p, K, c, act, states, atmosphere)"),
                        rates=_branches(count, "rates_{j}(p, K, act, act_dot, states, contraction_rate)"))


def copy_functions(module: types.ModuleType, names: Sequence[str], replace: dict[str, Any]) -> types.ModuleType:
    """A module object holding copies of `module`'s functions `names`, whose globals are
    `module`'s with `replace` on top (and the copies themselves). It keeps `module`'s name:
    numba's disk cache names a compiled function's module, and re-imports it on loading."""
    copy = types.ModuleType(module.__name__, module.__doc__)
    copy.__dict__.update({k: v for k, v in vars(module).items() if not k.startswith("__")})
    copy.__dict__.update(replace)
    for fname in names:
        f = getattr(module, fname)
        clone = types.FunctionType(f.__code__, copy.__dict__, f.__name__, f.__defaults__, f.__closure__)
        clone.__qualname__, clone.__doc__ = f.__qualname__, f.__doc__
        setattr(copy, fname, clone)
    return copy


@functools.lru_cache(maxsize=8)
def bodies_for(laws: tuple[MuscleLaw, ...]) -> types.ModuleType:
    """The bodies whose muscle seam dispatches over `laws` (law j has code j)."""
    namespace: dict[str, Any] = {"__name__": __name__, "W_MUSCLE": L.W.muscle, "W_ATMOSPHERE": L.W.atmosphere_pa, "K": L.LAW_WORDS}
    for j, law in enumerate(laws):
        namespace.update({f"gain_{j}": law.tendon_gain, f"bias_{j}": law.tendon_bias, f"rates_{j}": law.state_rates})
    source = seam_source(len(laws))
    filename = f"<hurex_mj muscle seam of {', '.join(law.name for law in laws)}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)  # for tracebacks
    exec(compile(source, filename, "exec"), namespace)
    seam = {name: namespace[name] for name in bodies.SEAM}
    return copy_functions(bodies, [f.__name__ for f in bodies.FUNCTIONS], seam)


def body_functions(module: types.ModuleType) -> tuple[Callable[..., Any], ...]:
    """A copy's functions in registration order (callees first): the seam, then the bodies."""
    return tuple(getattr(module, name) for name in bodies.SEAM) + tuple(
        getattr(module, f.__name__) for f in bodies.FUNCTIONS)
