"""Kalman filters of one strut: models, batched filter and smoother, steady state, tuning.

The pure functions (:func:`run_filter`, :func:`rts_smooth`, ...) work on
arrays batched over leading axes; :class:`StrutFilter` is the step-by-step
wrapper and :func:`fuse_strut` the whole-recording fusion. The
``filterpy`` reference the tests compare them with is ``tests/reference_filters.py``.
"""

from estimation.filters.kalman import (
    FilterRun,
    covariance_pass,
    innovation,
    predict,
    run_filter,
    update,
)
from estimation.filters.models import (
    StateSpaceModel,
    StrutModelSpec,
    paper_model,
    strut_model,
    van_loan,
    white_jerk_q,
)
from estimation.filters.smoother import rts_smooth
from estimation.filters.steady_state import SteadyState, run_steady_state, steady_state
from estimation.filters.strut_filter import (
    FLAGS,
    FilterState,
    FusedStrut,
    StepResult,
    StrutFilter,
    fuse_strut,
)
from estimation.filters.tuning import TuningResult, log_likelihood, tune

__all__ = [
    "FLAGS",
    "FilterRun",
    "FilterState",
    "FusedStrut",
    "StateSpaceModel",
    "SteadyState",
    "StepResult",
    "StrutFilter",
    "StrutModelSpec",
    "TuningResult",
    "covariance_pass",
    "fuse_strut",
    "innovation",
    "log_likelihood",
    "paper_model",
    "predict",
    "rts_smooth",
    "run_filter",
    "run_steady_state",
    "steady_state",
    "strut_model",
    "tune",
    "update",
    "van_loan",
    "white_jerk_q",
]
