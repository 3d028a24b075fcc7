"""A suite's GR problems as files, and other recognizers' answers back into results.

* :func:`write_traces`: every problem as one JSON line (observations,
  goals, conditions, the answer), for any domain;
* :func:`write_pddl_dataset`: the plan-recognition-as-planning archives
  (``domain.pddl``, ``template.pddl``, ``hyps.dat``, ``obs.dat``,
  ``real_hyp.dat``) for domains with a PDDL model;
* :func:`score_predictions`: a predictions file (posteriors or recognized
  goals per problem, from a recognizer that ran on those files) scored by
  the harness into a results file like any run's.

From the shell: ``gdgr-bench dataset`` and ``gdgr-bench score``.
"""

from gdgr_bench.datasets.pddl import write_pddl_dataset
from gdgr_bench.datasets.predictions import PredictionsError, load_predictions, score_predictions
from gdgr_bench.datasets.traces import problem_rows, write_traces

__all__ = [
    "PredictionsError",
    "load_predictions",
    "problem_rows",
    "score_predictions",
    "write_pddl_dataset",
    "write_traces",
]
