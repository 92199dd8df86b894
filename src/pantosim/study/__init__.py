"""Studies: sweeps over case keys, run on local processes or a Dask cluster, losing nothing.

``spec`` reads and expands a study file, ``runner`` runs its cases (a pool or Dask, worker
deaths, resumes), ``tables`` writes study.csv and study.nc, ``store`` the histories of every
case in one NetCDF store, and ``finish`` the figures and report of a finished study.
"""

from .runner import StudyOutcome, finished_summary, run_batch, run_case, run_study, worker_init
from .spec import Criteria, Study, StudyCase, StudySpec, load_study, study_from_dict
from .store import open_study_histories, write_study_histories
from .tables import study_summary, table_rows, write_tables

__all__ = [
    "Criteria",
    "Study",
    "StudyCase",
    "StudyOutcome",
    "StudySpec",
    "finished_summary",
    "load_study",
    "open_study_histories",
    "run_batch",
    "run_case",
    "run_study",
    "study_from_dict",
    "study_summary",
    "table_rows",
    "worker_init",
    "write_study_histories",
    "write_tables",
]
