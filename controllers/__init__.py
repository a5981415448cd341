"""Controllers for the HuREx knee twin, installed as ``hurex_mj.controllers`` (layer 4).

| name | class | paper |
|---|---|---|
| ``pid`` | :class:`ImpedancePID` | section 4.1, Fig 4: impedance (PD) -> cable forces -> one force PID per PMA |
| ``ff_pid`` | :class:`FeedforwardPID` | section 4.2, Fig 5: eqs 12-14 feed-forward duties + the same feedback |

Both follow :class:`hurex_mj.controllers.base.Controller` (``sample_time``, ``reset()``,
``step(t, measurement, reference) -> (duty0, duty1)``), are built from the NOMINAL
parameters only and take their gains as a frozen :class:`FeedbackGains`.
``make_controller(name, nominal=None, **options)`` builds one by name; the options are
the declared fields of :class:`FeedbackGains` (and of :class:`FeedforwardSettings` for
``ff_pid``), listed by ``controller_options(name)``.
"""

from __future__ import annotations

import dataclasses

from hurex_mj.controllers.base import Controller, ReferenceSample
from hurex_mj.controllers.feedforward import FeedforwardPID, FeedforwardSettings
from hurex_mj.controllers.gains import FeedbackGains
from hurex_mj.controllers.impedance_pid import ImpedancePID
from hurex_mj.core.fields import InputError, Spec
from hurex_mj.physics.params import TwinParams

CONTROLLERS = {"pid": ImpedancePID, "ff_pid": FeedforwardPID}


def controller_specs(name: str) -> dict[str, Spec]:
    """Option name -> declaration of every option controller `name` accepts."""
    return _lookup(name).option_specs()


def controller_fields(name: str) -> dict[str, dataclasses.Field]:
    """Option name -> the declared dataclass field (default, spec, meaning) of controller `name`."""
    return _lookup(name).option_fields()


def controller_options(name: str) -> list[str]:
    """The keyword options controller `name` accepts."""
    return list(controller_specs(name))


def _lookup(name: str):
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown controller {name!r}; valid names: {', '.join(CONTROLLERS)}") from None


def make_controller(name: str, nominal: TwinParams | None = None, **options) -> Controller:
    """The controller `name` (one of :data:`CONTROLLERS`) for the nominal parameters `nominal`.

    Unknown names and options raise ``ValueError`` listing the valid ones; a bad value
    raises ``ValueError`` naming the option and its allowed range.
    """
    cls = _lookup(name)
    valid = controller_options(name)
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise InputError(f"unknown option(s) {', '.join(unknown)} for controller {name!r}; "
                         f"valid options: {', '.join(valid)}")
    return cls(nominal, **options)


__all__ = ["CONTROLLERS", "make_controller", "controller_options", "controller_specs", "controller_fields", "ImpedancePID",
           "FeedforwardPID", "FeedbackGains", "FeedforwardSettings", "Controller", "ReferenceSample"]
