"""Design studies: sweeps and random draws of scenario fields, run locally or on dask.

    from towline.study import load_study, run_study, write_table
    study = load_study("speed.toml")
    run = run_study(study, "speed.parquet")          # all local cores
    write_table(run.table, "speed.parquet")

See :mod:`towline.study.spec` for the study file, :mod:`towline.study.cases` for what a case
computes, :mod:`towline.study.engine` for backends, the journal and the table.
"""

from .engine import StudyRun, build_table, journal_path, read_table, run_study, write_table
from .spec import Case, Parameter, Study, load_study, study_from_dict

__all__ = ["Case", "Parameter", "Study", "StudyRun", "build_table", "journal_path",
           "load_study", "read_table", "run_study", "study_from_dict", "write_table"]
