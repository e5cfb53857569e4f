"""The simulator's public API, from its modules (``from rover_terramech import sim``).

:mod:`.scenario` (scenarios and their dynamics), :mod:`.runner` (batch and single runs),
:mod:`.controller` (the pitch controller's law on simulated time), :mod:`.summary`
(summary.json) and :mod:`.output` (run directory, CSV, rosbag2).
"""

from .output import csv_columns, timeseries_table, write_bag, write_run_dir, write_timeseries_csv
from .runner import MODES, BatchResult, RunResult, run, run_modes, simulate_batch
from .scenario import (
    Scenario,
    condition_scenario,
    load_scenario,
    scenario_dynamics,
    scenario_from_mapping,
    scenario_names,
    scenario_path,
)
from .summary import summarize

__all__ = [
    "MODES",
    "BatchResult",
    "RunResult",
    "Scenario",
    "condition_scenario",
    "csv_columns",
    "load_scenario",
    "run",
    "run_modes",
    "scenario_dynamics",
    "scenario_from_mapping",
    "scenario_names",
    "scenario_path",
    "simulate_batch",
    "summarize",
    "timeseries_table",
    "write_bag",
    "write_run_dir",
    "write_timeseries_csv",
]
