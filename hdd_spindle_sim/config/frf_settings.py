"""Every setting of the FRF estimation as one value, :class:`FrfSettings`, each setting defined once.

A setting's one definition is its field here: name, default, allowed range or choices, unit, the
config section that holds its YAML key (``sweep.record_length_s``, ``frf.window``), its text (the
analyzer parameter's description, the ``analyze`` option's help), its deprecated aliases and its
wire sentinel. From it follow the FRF fields of the config's ``sweep`` and ``frf`` sections
(:func:`setting_field`), the analyzer's parameters (``nodes/_params.declare_frf_settings``), the
options of ``hdd-spindle-rig analyze`` (``cli/offline_commands.py``) and the ``FrfSettings`` message the analyzer
publishes once on ``/frf/settings`` (:mod:`hdd_spindle_sim.io.msg_codec`).

**Wire form.** Parameters, options and messages have no None: ``force_window_s`` is None
("automatic": the pre-trigger, the hammer contact and 1 ms) in the config and 0 on the wire.
:meth:`FrfSettings.wire` and :meth:`FrfSettings.from_wire` are the one place that converts.

Errors are one line naming the config key, the value and what is allowed, as the config's own:
``frf.exponential_end_value=1.5: must be > 0 and < 1``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from typing import Any, Mapping

from ..errors import ConfigError
from .fields import _allowed, _Checked, _param

#: The FRF windows (analysis/windows.py implements them).
FRF_WINDOWS = ("rectangular", "force_exponential")
#: The FRF estimators (analysis/frf_estimate.py implements them; its ESTIMATORS is this tuple).
FRF_ESTIMATORS = ("H1", "H2", "Hv")


def _setting(default: Any, section: str, description: str, *, unit: str = "", aliases: tuple[str, ...] = (),
             wire_none: float | None = None, message_field: str | None = None, **limits: Any) -> Any:
    """A field of :class:`FrfSettings`: its config field (``_param``) and the rest of its definition.

    ``wire_none`` stands for None on the wire; ``message_field`` is the name of the message field
    where it carries the unit the setting's name leaves out (``hv_noise_ratio_m2_per_n2``).
    """
    return _param(default, section=section, description=description, unit=unit, aliases=aliases,
                  wire_none=wire_none, message_field=message_field or None, **limits)


class FrfSettingsWarning(FutureWarning):
    """A deprecated name of an FRF setting was used (an ``analyze`` option)."""


@dataclass(frozen=True)
class FrfSettings(_Checked):
    """How each sweep step's FRF is estimated from its impact records, and the per-step modal fit.

    The record length, the pre-trigger and the hits per step are config keys of ``sweep`` (the sweep
    fires its hits by them, the analysis cuts its records by them), the others of ``frf``. The
    paper's as-measured setting (Sec. 6.1: one hit, 0.1 s) is the example configs' variant
    ``as_measured``.
    """

    record_length_s: float = _setting(0.1, "sweep", "record length per hit", unit="s", gt=0.0, le=60.0)
    pre_trigger_s: float = _setting(0.002, "sweep", "samples kept before the trigger", unit="s", ge=0.0, le=1.0)
    impacts_per_step: int = _setting(1, "sweep", "hits averaged per step (the first N)", ge=1, le=100,
                                     aliases=("n_averages",))
    estimator: str = _setting("H1", "frf", "FRF estimator: H1 (noise on the response), H2, Hv (total least "
                              "squares)", choices=FRF_ESTIMATORS)
    hv_noise_ratio: float = _setting(1.0, "frf", "Hv only: response- over force-noise spectrum (Hv -> H1 as it "
                                     "grows, -> H2 as it shrinks)", unit="(m/N)^2", gt=0.0,
                                     message_field="hv_noise_ratio_m2_per_n2")
    window: str = _setting("rectangular", "frf", "rectangular: records as cut; force_exponential: a force window "
                           "on the force and the same exponential on force and response", choices=FRF_WINDOWS)
    exponential_end_value: float = _setting(0.01, "frf", "the exponential window's value at the record end",
                                            gt=0.0, lt=1.0)
    force_window_s: float | None = _setting(None, "frf", "force window length (0: automatic, the pre-trigger, "
                                            "the hammer contact and 1 ms)", unit="s", gt=0.0, wire_none=0.0)
    modal_fit: bool = _setting(True, "frf", "identify every visible mode's pole per step (/frf/modes)")
    visible_mode_threshold: float = _setting(0.01, "frf", "a model mode is visible (fitted) when its peak "
                                             "receptance is at least this fraction of the largest", gt=0.0, le=1.0)

    def _check_relations(self) -> None:
        check_record(self.pre_trigger_s, self.record_length_s)

    @classmethod
    def of_config(cls, config: Any) -> "FrfSettings":
        """Return the FRF settings of a :class:`~hdd_spindle_sim.config.SpindleConfig`."""
        return cls(**{f.name: getattr(getattr(config, f.metadata["section"]), f.name) for f in SETTING_FIELDS})

    def applied_to(self, config: Any) -> Any:
        """Return ``config`` with its FRF settings (in its ``sweep`` and ``frf`` sections) replaced by these."""
        by_section: dict[str, dict[str, Any]] = {}
        for f in SETTING_FIELDS:
            by_section.setdefault(f.metadata["section"], {})[f.name] = getattr(self, f.name)
        return config.replace(**{name: dataclasses.replace(getattr(config, name), **values)
                                 for name, values in by_section.items()})

    def wire(self) -> dict[str, Any]:
        """``{name: value}`` as parameters, options and messages carry them: bool, int, str or float,
        None as the setting's sentinel."""
        return {f.name: _wire_value(f, getattr(self, f.name)) for f in SETTING_FIELDS}

    @classmethod
    def from_wire(cls, values: Mapping[str, Any], base: "FrfSettings | None" = None) -> "FrfSettings":
        """Return ``base`` (default: the defaults) with the settings ``values`` (wire form, by name) set.

        Raises
        ------
        ConfigError
            A name that is no setting, or a value its setting does not allow (one line).
        """
        unknown = [name for name in values if name not in SETTINGS]
        if unknown:
            raise ConfigError(f"{unknown[0]}: not an FRF setting; allowed: " + ", ".join(SETTINGS))
        changes = {}
        for name, value in values.items():
            sentinel = SETTINGS[name].metadata["wire_none"]
            changes[name] = None if sentinel is not None and value == sentinel else value
        return dataclasses.replace(base or cls(), **changes)


def _wire_value(f: dataclasses.Field, value: Any) -> Any:
    if value is None:
        return f.metadata["wire_none"]
    if isinstance(value, (bool, str)):
        return value
    return int(value) if isinstance(f.default, int) and not isinstance(f.default, bool) else float(value)


def check_record(pre_trigger_s: float, record_length_s: float) -> None:
    """Raise the one-line ConfigError unless the pre-trigger is shorter than the record."""
    if pre_trigger_s >= record_length_s:
        raise ConfigError(f"sweep.pre_trigger_s={pre_trigger_s:g}: must be < sweep.record_length_s={record_length_s:g}")


#: The fields of :class:`FrfSettings` in order, and the same by name.
SETTING_FIELDS: tuple[dataclasses.Field, ...] = dataclasses.fields(FrfSettings)
SETTINGS: dict[str, dataclasses.Field] = {f.name: f for f in SETTING_FIELDS}


def setting_field(name: str) -> Any:
    """Return a config section's field defined by the FRF setting ``name``: its default, range and choices."""
    f = SETTINGS[name]
    m = f.metadata
    return _param(f.default, gt=m["gt"], ge=m["ge"], lt=m["lt"], le=m["le"], choices=m["choices"])


def message_field(f: dataclasses.Field) -> str:
    """The name of the message field that carries setting ``f`` (``FrfSettings.msg``)."""
    return f.metadata["message_field"] or f.name


def allowed_text(f: dataclasses.Field) -> str:
    """What setting ``f`` allows on the wire, as refusals say it after "must be" (``> 0 and < 1``,
    ``one of 'H1', 'H2', 'Hv'``, ``> 0, or 0 (automatic)``)."""
    if isinstance(f.default, bool):
        return "true or false"
    text = _allowed(f).removeprefix("must be ")
    sentinel = f.metadata["wire_none"]
    return text if sentinel is None else f"{text}, or {sentinel:g} (automatic)"


def wire_range(f: dataclasses.Field) -> tuple[float, float] | None:
    """The closed range ``(low, high)`` of a numeric setting's wire values, as a parameter range says
    it: a strict bound is the next float inside it, an open side the largest float, the sentinel inside.
    None for a choice or a flag."""
    m = f.metadata
    if m["choices"] or isinstance(f.default, (bool, str)):
        return None
    big = sys.float_info.max
    low = m["ge"] if m["ge"] is not None else -big if m["gt"] is None else math.nextafter(m["gt"], math.inf)
    high = m["le"] if m["le"] is not None else big if m["lt"] is None else math.nextafter(m["lt"], -math.inf)
    if m["wire_none"] is not None:
        low, high = min(low, m["wire_none"]), max(high, m["wire_none"])
    return low, high


def deprecated_name(alias: str, name: str) -> str:
    """The warning text of the deprecated name ``alias`` (a parameter or an option) of ``name``."""
    return f"{alias} is deprecated: use {name} (the same setting)"
