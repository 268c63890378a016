"""cowsim — the Python API of the multiscale Circle of Willis simulator (docs/python-api.md).

    import cowsim
    scen = cowsim.load_scenario("baseline", oned={"enabled": False})
    res = cowsim.simulate(scen)                  # in-process; transport="ros" over ROS 2
    res.status, res.vessels, res.territories, res.attribution, res.waveforms

A thin package over the others: the run and its transports are cow_coordinator's, the studies
(sweep, autoregulation_curve, collateral_curve) cow_studies'. Every number is the one `cow run` gives."""
from cow_coordinator.api import STATUSES, TRANSPORTS, Result, Waveforms, simulate
from cow_coordinator.run_dir import load_result
from cow_cam.options import CamOptions
from cow_coordinator.scenario import OuterOptions, Scenario, Timeouts, defaults_yaml, load_scenario
from cow_heart.options import HeartOptions
from cow_inversion.options import EnsembleOptions, InversionOptions
from cow_network.options import AnatomyOptions, CollateralOptions, OneDOptions, StenosisOptions
from cow_interfaces.errors import ConfigError, CowError, NumericalError
from cow_studies.autoregulation import AutoregulationCurve, autoregulation_curve
from cow_studies.collaterals import CollateralCurve, collateral_curve
from cow_studies.dynamic_autoregulation import dynamic_autoregulation
from cow_studies.sweep import SweepResult, sweep

__version__ = "0.1.0"

__all__ = ["load_scenario", "simulate", "load_result", "sweep", "autoregulation_curve", "collateral_curve",
           "dynamic_autoregulation",
           "Scenario", "Result", "Waveforms", "SweepResult", "AutoregulationCurve",
           "CollateralCurve", "HeartOptions", "CamOptions", "AnatomyOptions", "StenosisOptions",
           "CollateralOptions", "OneDOptions", "OuterOptions", "InversionOptions",
           "EnsembleOptions", "Timeouts",
           "defaults_yaml", "ConfigError", "CowError", "NumericalError", "STATUSES",
           "TRANSPORTS"]
