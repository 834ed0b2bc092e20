"""Identification: from a user's measurements to a model piezoscan simulates and controls.

- :mod:`.data` reads CSV/NPZ records with named columns and units and validates them;
- :mod:`.excitation` makes the signals to play on the rig;
- :mod:`.hysteresis_fit` fits the asymmetric Bouc-Wen actuator (eq. 9);
- :mod:`.stage_fit` fits the stage axis (eq. 41) from a step or an FRF;
- :mod:`.model_file` reads and writes the TOML model file;
- :mod:`.simulated` runs the identification on piezoscan's simulated rig;
- :mod:`.plots` draws data against fit.
"""

from .data import Record, from_arrays, read_record, validate
from .excitation import generate, write_csv
from .hysteresis_fit import HysteresisFit, fit_hysteresis, hysteresis_record
from .model_file import load_model, save_model
from .simulated import IdentifiedModel, identify_from_simulation, rig_record
from .stage_fit import StageFit, estimate_frf, fit_frf, fit_step, stage_input

__all__ = [
    "Record",
    "from_arrays",
    "read_record",
    "validate",
    "generate",
    "write_csv",
    "HysteresisFit",
    "fit_hysteresis",
    "hysteresis_record",
    "StageFit",
    "fit_step",
    "fit_frf",
    "estimate_frf",
    "stage_input",
    "load_model",
    "save_model",
    "IdentifiedModel",
    "identify_from_simulation",
    "rig_record",
]
