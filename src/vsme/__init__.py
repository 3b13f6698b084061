"""vsme: the variable structure multi-rate estimator of Ohno & Horowitz (2005) for
hard-disk-drive seek control.

Design (pure, fast to import)
-----------------------------
multirate_model, rigid_body_plant, ContinuousPlant : the multi-rate ZOH model (Eqs. 2-3, 37)
design_estimator, EstimatorDesign : VSME / conventional estimator gains (Eq. 17)
design_regulator, RegulatorDesign : sliding-hyperplane regulator (Eqs. 23-32)
combined_closed_loop, ultimate_bound : Eq. 36 and Eq. 22
design_controller, Design : the whole design from a configuration
load_config, parse_config, default_config, preset_toml : TOML configuration

Simulation (numba is loaded on the first simulation, not on import)
-------------------------------------------------------------------
SeekSystem : design, simulated drive and settings built from one configuration
simulate_seeks, SeekSpec, SeekResults : the batched seek engine
SeekStatus : how a simulated seek ended (the ``status`` metric and campaign column)
DriveModel : the simulated drive (modes, delay, DAC/ADC, noise, pivot friction)
Controller : the same controller one update at a time

Errors
------
VsmeError, ParameterError, ConfigError, DesignAssumptionError, SimulationError, StorageError

Examples
--------
>>> import vsme
>>> d = vsme.design_controller()
>>> round(float(d.estimator.K[0, 0]), 2)          # Eq. 38
600.45
"""

from __future__ import annotations

from ._errors import ConfigError, DesignAssumptionError, ParameterError, SimulationError, StorageError, VsmeError
from ._version import __version__
from .config.loader import Config, default_config, load_config, parse_config, preset_toml
from .design.analysis import CombinedLoop, UltimateBound, combined_closed_loop, to_statespace, ultimate_bound
from .design.core import Design, design_controller
from .design.estimator import EstimatorDesign, design_estimator
from .design.poles import butterworth_poles, real_poles
from .design.regulator import RegulatorDesign, design_regulator
from .discretise.multirate import ContinuousPlant, MultirateModel, multirate_model, rigid_body_plant
from .discretise.zoh import zoh, zoh_delayed
from .plant.drive import DriveModel
from .runtime.controller import Controller
from .simulate.seeks import SeekResults, simulate_seeks
from .simulate.spec import SeekSpec
from .simulate.status import SeekStatus
from .simulate.system import SeekSystem

__all__ = [
    "__version__",
    "VsmeError", "ParameterError", "ConfigError", "DesignAssumptionError", "SimulationError", "StorageError",
    "Config", "default_config", "load_config", "parse_config", "preset_toml",
    "ContinuousPlant", "MultirateModel", "multirate_model", "rigid_body_plant", "zoh", "zoh_delayed",
    "butterworth_poles", "real_poles",
    "EstimatorDesign", "design_estimator", "RegulatorDesign", "design_regulator",
    "CombinedLoop", "UltimateBound", "combined_closed_loop", "ultimate_bound", "to_statespace",
    "Design", "design_controller",
    "SeekSystem", "SeekSpec", "SeekResults", "SeekStatus", "simulate_seeks", "DriveModel", "Controller",
]
