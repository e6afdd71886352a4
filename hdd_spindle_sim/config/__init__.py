"""Frozen configuration of a spindle rig, and the one YAML loader that builds it.

Every value of Yang & Chen (2002), Table 1, is a default of a section field, cited on the field.
Fields are SI; the YAML keys of the few fields that users think of in other units carry the unit
(``contact_angle_deg``, ``start_speed_rpm``) and are converted by the field's scale. Errors are
:class:`~hdd_spindle_sim.errors.ConfigError` with one line naming the YAML key, the value and what
is allowed, e.g. ``bearings.contact_angle_deg=95.0: must be > 0 and < 90``.

Modules:

- :mod:`.fields`: a field with its allowed range (``_param``), its check, the allowed-range text;
- :mod:`.sections`: the sections (``disk``, ``stack``, ..., ``frf``) and :class:`SpindleConfig`;
- :mod:`.frf_settings`: :class:`FrfSettings`, every FRF setting as one value, each defined once (the
  ``sweep`` and ``frf`` sections, the analyzer's parameters and ``analyze``'s options follow from it);
- :mod:`.runout`: the runout test's sections (``unbalance``, ``disk_runout``, ``hub_runout``, ``probe``);
- :mod:`.disk_flutter`: the ``disk_flutter`` section (airflow pressure on the disks, a seeded random NRRO source);
- :mod:`.loader`: YAML 1.2 parsing, variants, ``--set`` overrides, :func:`load_config`;
- :mod:`.text`: the one parser of numbers and speed ranges typed as text (CLI options, ``--fit``).

Adding a section takes one frozen dataclass and one registry line:

1. in :mod:`.sections` (or a module of its own, imported there), a ``@dataclass(frozen=True)``
   subclass of ``_Checked`` with ``SECTION = "name"`` and fields declared with ``_param(default,
   gt=/ge=/lt=/le=, choices=, yaml_key=, scale=)`` (and ``_check_relations`` for cross-field rules);
2. the registry line: a field ``name: NameConfig = field(default_factory=NameConfig)`` of
   :class:`SpindleConfig`, whose field order is the order of the YAML form.

The loader, ``--set``, ``config_to_dict``, ``real_valued_keys``, ``field_bounds``, the study keys and
the recorded config in a bag all follow from :data:`SECTION_CLASSES`, which is read off
:class:`SpindleConfig`'s fields (a section whose ``SECTION`` differs from its field name is refused
at import).

Reference: J.P. Yang, S.X. Chen, Vibration predictions and verifications of disk drive spindle system
with ball bearings, Computers & Structures 80 (2002) 1409-1418.
"""

from .loader import (apply_overrides, config_from_dict, config_to_dict, field_bounds, load_config,
                     load_config_data, parse_yaml, read_yaml_file, real_valued_keys)
from .frf_settings import FRF_ESTIMATORS, FRF_WINDOWS, FrfSettings
from .sections import (SECTION_CLASSES, BearingConfig, DiskConfig, FrfConfig, HammerConfig, HubConfig, SpindleConfig,
                       StackConfig, StatorConfig, SweepConfig, VibrometerConfig, WavinessConfig)
from .fluid_bearing import ConfigWarning, FluidBearingConfig
from .text import MAX_SPEEDS, parse_number, parse_rpm, parse_rpm_range

__all__ = [
    "BearingConfig", "ConfigWarning", "DiskConfig", "FRF_ESTIMATORS", "FRF_WINDOWS", "FluidBearingConfig", "FrfConfig",
    "FrfSettings", "HammerConfig", "HubConfig", "MAX_SPEEDS", "SECTION_CLASSES", "SpindleConfig", "StackConfig",
    "StatorConfig", "SweepConfig", "VibrometerConfig", "WavinessConfig", "apply_overrides", "config_from_dict",
    "config_to_dict", "field_bounds", "load_config", "load_config_data", "parse_number", "parse_rpm",
    "parse_rpm_range", "parse_yaml", "read_yaml_file", "real_valued_keys",
]
