"""pantosim: dynamic interaction of railway pantographs and overhead contact lines.

Public API:

- ``load_case(path, overrides=None) -> Case``: read and validate a TOML case file.
- ``simulate(case, *, solver=None, progress=None) -> Result``: run it.
- ``Simulator(case)``: the stepping simulator (``advance``, ``get_state``/``set_state``,
  ``set_speed``, ``set_base``, ``result``).
- ``Result``: ``.dataset`` (xarray), ``.summary`` (dict of summary.json), ``.save(dir)``.
- ``open_result(path) -> Result``: re-open a saved run folder or result.nc, checked.
- ``open_study_histories(study_dir)``: a study's histories, case × pantograph × sample, lazily.
- ``CaseError``, ``SimulationDiverged``: the errors callers should expect.
"""

from ._version import __version__
from .case import Case, case_from_dict, load_case
from .errors import CaseError, SimulationDiverged
from .results import Result, open_result
from .simulator import Simulator, SimulatorState, simulate
from .study.store import open_study_histories

__all__ = [
    "Case",
    "CaseError",
    "Result",
    "SimulationDiverged",
    "Simulator",
    "SimulatorState",
    "__version__",
    "case_from_dict",
    "load_case",
    "open_result",
    "open_study_histories",
    "simulate",
]
