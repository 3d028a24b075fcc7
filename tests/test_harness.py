from __future__ import annotations

import functools
import io
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import _procs
import numpy as np
import pytest
from rich.console import Console

from gdgr_bench.core import validate_posterior
from gdgr_bench.harness import (
    MAX_RESULTS_BYTES,
    Results,
    evaluate,
    journal_path,
    load_results,
    validate_results,
)
from gdgr_bench.harness.evaluate import (
    CheckoutChangedWarning,
    RecognizerSource,
    _Run,
    _run_task,
    _Task,
    run_key_of,
)
from gdgr_bench.harness.numerics import NUMERICS_ENV, numerics_differences
from gdgr_bench.harness.progress import LineProgress, problem_bar
from gdgr_bench.harness.results import (
    combined_package,
    hardware_info,
    package_info,
    quick_check,
    same_tracked_content,
    tracked_changes,
)
from gdgr_bench.recognizers.floors import UniformRecognizer
from gdgr_bench.status import report_status
from gdgr_bench.suites import get_suite

TINY = "gdgr/minigrid-tiny-v0"
ROOT = Path(__file__).resolve().parents[1]


# ------------------------------------------------------- test recognizers
@dataclass
class FaultyConfig:
    faults: tuple[str, ...] = ("ok", "raise", "nan", "hang")
    exit_on_goal: str = ""


class FaultyRecognizer(UniformRecognizer):
    """Problem n (counted per instance) misbehaves as ``config.faults[n]``."""

    name = "faulty"

    def __init__(self, config: FaultyConfig | None = None, seed: int = 0) -> None:
        super().__init__(None, seed)
        self.config = config or FaultyConfig()
        self.problems = -1

    def reset_problem(self) -> None:
        self.problems += 1

    def adapt_goals(self, goals, budget) -> None:
        super().adapt_goals(goals, budget)
        if goals[0].name == self.config.exit_on_goal:
            os._exit(3)

    def _fault(self) -> str:
        return self.config.faults[self.problems % len(self.config.faults)]

    def observe(self, step) -> None:
        if self._fault() == "raise":
            raise RuntimeError("boom in observe")
        if self._fault() == "hang":
            time.sleep(600)

    def posterior(self) -> np.ndarray:
        if self._fault() == "nan":
            return np.full(self._posterior.size, np.nan)
        return self._posterior


@dataclass
class MemoryConfig:
    sleep: float = 0.0


class MemoryRecognizer(UniformRecognizer):
    """Deterministic and memory-dependent: tilts towards goal (#solved problems % k)."""

    name = "memory"

    def __init__(self, config: MemoryConfig | None = None, seed: int = 0) -> None:
        super().__init__(None, seed)
        self.config = config or MemoryConfig()
        self.solved = 0
        self.seen = 0

    def observe(self, step) -> None:
        self.seen += 1
        if self.config.sleep:
            time.sleep(self.config.sleep)

    def posterior(self) -> np.ndarray:
        k = self._posterior.size
        p = np.ones(k)
        p[(self.solved + self.seen) % k] += 1.0
        return p / p.sum()

    def reset_problem(self) -> None:
        self.seen = 0

    def update_memory(self, outcome) -> None:
        self.solved += 1 + int(outcome.guess)


class StatefulRecognizer(MemoryRecognizer):
    """The same, with get_state / set_state (resume restores instead of replaying)."""

    name = "stateful"

    def get_state(self) -> dict:
        return {"solved": self.solved, "posterior": self._posterior}

    def set_state(self, state: dict) -> None:
        self.solved = int(state["solved"])
        self._posterior = np.asarray(state["posterior"])


class LeavingRecognizer(MemoryRecognizer):
    """``memory`` (with its ``sleep``) that starts a process it never waits for, as a
    careless planner call does."""

    name = "leaving"

    def adapt_goals(self, goals, budget) -> None:
        super().adapt_goals(goals, budget)
        subprocess.Popen(["sleep", LEFT_BEHIND])


#: The sleeping child's argument, to find it by.
LEFT_BEHIND = "4321.123"


def _left_behind() -> list[int]:
    return sorted(_procs.matching(f"sleep {LEFT_BEHIND}"))


class PractisingRecognizer(UniformRecognizer):
    """Takes 7 env steps per goal set: 3 in the domain it is given, 4 in a copy it builds."""

    name = "practising"

    def adapt_goals(self, goals, budget) -> None:
        super().adapt_goals(goals, budget)
        from gdgr_bench.domains import make_domain

        for domain, steps in ((self._domain, 3), (make_domain(self._domain.spec), 4)):
            env = domain.make_env(goals[0], view="symbolic")
            env.reset(seed=0)
            for _ in range(steps):
                env.step(2)
            env.close()

    def adapt_domain(self, domain, budget) -> None:
        super().adapt_domain(domain, budget)
        self._domain = domain


class PlanningRecognizer(UniformRecognizer):
    """Spends about 0.4 s of CPU per goal set in a subprocess, as R&G's planner does."""

    name = "planning"

    def adapt_goals(self, goals, budget) -> None:
        super().adapt_goals(goals, budget)
        busy = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.4: pass"
        subprocess.run([sys.executable, "-c", busy], check=True)


# ------------------------------------------------------------------- tests
class ReportingRecognizer(UniformRecognizer):
    """Says where its goal adaptation is, as a long training would."""

    def adapt_goals(self, goals, budget):
        super().adapt_goals(goals, budget)
        report_status(f"learning {len(goals)} goals")


def test_a_long_phase_says_where_it_is_in_the_bar():
    messages: list[tuple] = []
    task = _Task(
        RecognizerSource.of(ReportingRecognizer), get_suite(TINY), "test", 0, 0, 0, None, None
    )
    _run_task(task, messages.append)
    statuses = [m for m in messages if m[0] == "status"]
    # Every problem adapts its goals, but the sink sends at most one line per half second.
    problems = sum(m[0] == "record" for m in messages)
    assert 1 <= len(statuses) < problems
    first = messages.index(statuses[0])
    bar = problem_bar(plain=False)
    run = _Run(None, bar, bar.add_task("uniform", total=problems))
    for message in messages[: first + 1]:
        run.handle(message)
    goals = statuses[0][2].split()[1]
    assert bar.tasks[0].description == "seed 0 problem 0: adapt_goals"
    assert bar.tasks[0].fields["status"] == f"learning {goals} goals"
    following = messages.index(next(m for m in messages[first:] if m[0] == "phase"), first)
    for message in messages[first + 1 : following + 1]:  # the phase's cost, the next phase
        run.handle(message)  # the line goes with the next phase
    assert bar.tasks[0].fields["status"] == ""
    report_status("nobody listens")  # outside a run: a no-op


def test_with_two_workers_a_status_is_shown_beside_its_own_seed():
    bar = problem_bar(plain=False)
    run = _Run(None, bar, bar.add_task("uniform", total=4))
    run.handle(("start", 0, 3, False, {}))
    run.handle(("phase", 0, 3, "adapt_domain"))
    run.handle(("start", 1, 5, False, {}))
    run.handle(("phase", 1, 5, "inference"))  # seed 1 spoke last
    run.handle(("status", 0, "it 340/2048"))
    assert bar.tasks[0].description == "seed 0 problem 3: adapt_domain"
    assert bar.tasks[0].fields["status"] == "it 340/2048"


def test_a_status_has_a_line_of_its_own_on_an_80_column_terminal():
    bar = problem_bar(plain=False)
    task = bar.add_task("seed 10 problem 39: adapt_domain", total=40)
    status = "it 1340/2048 success 0.45 pointmaze goal space"
    bar.update(task, status=status)
    console = Console(file=io.StringIO(), width=80, color_system=None)
    for renderable in bar.get_renderables():
        console.print(renderable)
    lines = console.file.getvalue().splitlines()
    assert lines[0].startswith("seed 10 problem 39: adapt_domain") and "0/40" in lines[0]
    assert lines[1].strip() == status  # whole: beside the bar it was cut to 14 characters
    bar.update(task, status="")
    assert len(list(bar.get_renderables())) == 1


def test_a_log_gets_progress_lines_not_one_line_per_iteration():
    log = io.StringIO()
    lines = LineProgress(log, every=0.0, quiet=3600.0)
    task = lines.add_task("seed 0 problem 0: adapt_domain", total=4)
    lines.start()
    for i in range(100):  # a training's statuses: none written within `quiet`
        lines.update(task, status=f"it {i}/100")
    lines.advance(task)  # a problem done: a line
    lines.update(task, description="seed 0 problem 1: inference", status="")
    lines.stop()
    written = log.getvalue().splitlines()
    assert len(written) == 3, written
    assert written[0].endswith("0/4 seed 0 problem 0: adapt_domain · it 0/100")
    assert written[1].endswith("1/4 seed 0 problem 0: adapt_domain · it 99/100")
    assert written[2].endswith("1/4 seed 0 problem 1: inference")
    assert isinstance(problem_bar(plain=True), LineProgress)


def test_a_progress_reader_that_goes_away_does_not_end_the_run():
    class Gone(io.StringIO):
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")  # `gdgr-bench run ... 2>&1 | head -1`

    lines = LineProgress(Gone(), every=0.0)
    task = lines.add_task("seed 0 problem 0: inference", total=2)
    lines.advance(task)  # raised BrokenPipeError through the run, before its file was written
    lines.advance(task)


def test_steps_in_a_domain_the_recognizer_built_are_billed_too():
    # A recognizer cannot escape the cost accounting by practising in a domain
    # of its own making: the harness counts every env a domain built.
    records = evaluate(PractisingRecognizer, TINY, progress=False).to_dict()["records"]
    billed = [
        r["phases"]["adapt_goals"]["env_steps"] for r in records if "adapt_goals" in r["phases"]
    ]
    assert billed and set(billed) == {7}


@pytest.mark.skipif(sys.platform == "win32", reason="no child CPU accounting")
def test_cpu_of_a_planner_subprocess_is_billed():
    records = evaluate(PlanningRecognizer, TINY, progress=False).to_dict()["records"]
    cpu = [r["phases"]["adapt_goals"]["cpu_s"] for r in records if "adapt_goals" in r["phases"]]
    assert cpu and min(cpu) >= 0.35


def test_evaluate_uniform_records_and_validates(tmp_path):
    out = tmp_path / "u.json"
    results = evaluate("uniform", TINY, seeds=(0, 1), out=out, progress=False)
    assert len(results.records) == 8
    assert [(r["seed"], r["index"]) for r in results.records][:5] == [
        (0, 0),
        (0, 1),
        (0, 2),
        (0, 3),
        (1, 0),
    ]
    r0 = results.records[0]
    assert r0["status"] == "ok"
    assert len(r0["guesses"]) == r0["n_observations"] + 1 == len(r0["posteriors"])
    assert len(r0["latency_s"]) == r0["n_observations"]
    assert {"adapt_domain", "adapt_goals", "reset_problem", "inference", "update_memory"} <= set(
        r0["phases"]
    )
    assert "adapt_domain" not in results.records[1]["phases"]  # same domain
    assert r0["tags"]["observability"] and r0["tags"]["goal_count"] == str(len(r0["goals"]))
    assert not results.privileged and out.exists()
    assert not journal_path(out).exists()
    assert validate_results(out) == []
    package = results.data["package"]
    # Provenance: the revision and whether tracked files differed from it.
    assert package["git_dirty"] in (True, False, None)
    assert (package["git_revision"] is None) == (package["git_dirty"] is None)
    # And the floating-point paths, which decide whether another CPU reruns it.
    assert set(results.data["hardware"]["numerics"]["env"]) == set(NUMERICS_ENV)


def test_hardware_records_the_floating_point_paths(monkeypatch):
    import torch

    monkeypatch.setenv("MKL_CBWR", "COMPATIBLE")
    monkeypatch.delenv("ATEN_CPU_CAPABILITY", raising=False)
    info = hardware_info()["numerics"]
    assert info["env"]["MKL_CBWR"] == "COMPATIBLE" and info["env"]["ATEN_CPU_CAPABILITY"] is None
    assert info["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert numerics_differences(None, info) == []  # an older file: nothing known to differ
    assert numerics_differences(info, info) == []
    other = {**info, "cpu_vendor": "OtherVendor", "env": {**info["env"], "MKL_CBWR": None}}
    assert numerics_differences(other, info) == [
        f"cpu_vendor: OtherVendor -> {info['cpu_vendor']}",
        "MKL_CBWR: None -> COMPATIBLE",
    ]
    # A file written before torch was always imported knows no kernel set.
    assert numerics_differences({**info, "torch_cpu_capability": None}, info) == []


def test_hardware_record_does_not_depend_on_what_the_run_imported():
    # A floor on a warm suite cache never loaded torch, and its record said
    # None where a cold cache's said 1: merge refused the two parts of one run.
    code = (
        "import sys; from gdgr_bench.harness.results import hardware_info; "
        "assert 'torch' not in sys.modules; h = hardware_info(); "
        "print(h['torch_threads'], h['numerics']['torch_cpu_capability'])"
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    import torch

    assert out.stdout.split() == ["1", torch.backends.cpu.get_cpu_capability()]


def test_leaderboard_files_do_not_make_a_checkout_dirty(tmp_path):
    # A real repository: a recorded verification writes into leaderboard/,
    # and the runs after it must not call the unchanged code dirty.
    def git(*args: str) -> None:
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    (tmp_path / "gdgr_bench").mkdir()
    (tmp_path / "leaderboard" / "verifications").mkdir(parents=True)
    code = tmp_path / "gdgr_bench" / "core.py"
    report = tmp_path / "leaderboard" / "verifications" / "row.json"
    code.write_text("x = 1\n")
    report.write_text("{}\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "start")
    assert tracked_changes(tmp_path) is False
    report.write_text('{"verified": true}\n')
    assert tracked_changes(tmp_path) is False
    code.write_text("x = 2\n")
    assert tracked_changes(tmp_path) is True
    assert tracked_changes(tmp_path / "missing") is None  # no checkout there


def test_a_package_is_read_afresh_and_combined_by_the_files_its_revisions_hold(tmp_path):
    # A run reads its checkout at its start and end; a commit in between keeps
    # the first revision only if the files it ran are the same.
    def git(*args: str) -> str:
        out = subprocess.run(
            ["git", "-C", str(tmp_path), *args], check=True, capture_output=True, text=True
        )
        return out.stdout.strip()

    def commit(message: str) -> dict:
        git("add", ".")
        git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", message)
        return package_info(tmp_path)

    (tmp_path / "gdgr_bench").mkdir()
    (tmp_path / "leaderboard").mkdir()
    code = tmp_path / "gdgr_bench" / "core.py"
    code.write_text("x = 1\n")
    (tmp_path / "leaderboard" / "row.json").write_text("{}\n")
    git("init", "-q")
    start = commit("start")
    assert start["git_revision"] == git("rev-parse", "HEAD") and start["git_dirty"] is False
    (tmp_path / "leaderboard" / "row.json").write_text('{"verified": true}\n')
    board = commit("a submission")  # not cached: the new HEAD
    assert board["git_revision"] != start["git_revision"]
    assert same_tracked_content(start["git_revision"], board["git_revision"], tmp_path)
    assert combined_package([start, board], tmp_path) == start
    code.write_text("x = 2\n")
    edited = package_info(tmp_path)
    assert edited["git_revision"] == board["git_revision"] and edited["git_dirty"] is True
    assert combined_package([start, edited], tmp_path)["git_dirty"] is True
    changed = commit("code")
    assert not same_tracked_content(start["git_revision"], changed["git_revision"], tmp_path)
    assert combined_package([start, changed], tmp_path)["git_revision"] is None
    assert not same_tracked_content(start["git_revision"], "0" * 40, tmp_path)  # unknown to git
    assert not same_tracked_content("HEAD", "HEAD~1", tmp_path)  # only full revisions reach git
    unknown = {"git_revision": None, "git_dirty": None}
    assert combined_package([unknown, start], tmp_path)["git_revision"] is None
    assert combined_package([unknown, start], tmp_path)["git_dirty"] is None
    assert package_info(tmp_path / "missing")["git_revision"] is None


def test_a_resumed_run_from_other_code_keeps_no_revision_and_says_so(tmp_path):
    # The journal keeps the package its run started from; resumed from code
    # git cannot match to it, the results file names no revision.
    finished = evaluate("uniform", TINY, seeds=(0,), progress=False)
    out = tmp_path / "r.json"
    other = {**package_info(), "git_revision": "0" * 40, "git_dirty": False}
    # The checkout it started from, then those of earlier resumes.
    for first, *resumes in ([other], [package_info(), other], [other, package_info()]):
        lines = [{"type": "header", "run_key": run_key_of(finished), "package": first}]
        lines += [{"type": "resumed", "package": package} for package in resumes]
        journal_path(out).write_text("".join(json.dumps(line) + "\n" for line in lines))
        with pytest.warns(CheckoutChangedWarning, match="records no git revision"):
            resumed = evaluate("uniform", TINY, seeds=(0,), out=out, resume=True, progress=False)
        assert resumed.data["package"]["git_revision"] is None
    assert resumed.comparable()["records"] == finished.comparable()["records"]
    assert validate_results(out) == []
    # A fresh run from an unchanged checkout records it as it is, and warns of nothing.
    with warnings.catch_warnings():
        warnings.simplefilter("error", CheckoutChangedWarning)  # nothing changed here
        fresh = evaluate("uniform", TINY, seeds=(0,), out=out, progress=False, overwrite=True)
    assert fresh.data["package"] == package_info()


def test_a_posterior_is_checked_before_it_is_scored():
    checked = validate_posterior([0.25, 0.75], 2)
    assert checked.dtype == np.float64 and checked.tolist() == [0.25, 0.75]
    for bad, message in [
        ([1.0], "length 1, expected 2"),
        (None, "posterior is None"),
        (0.5, r"shape \(\), expected \(2,\)"),
        (np.array([[0.5, 0.5]]), r"shape \(1, 2\), expected \(2,\)"),
        ([0.5, float("nan")], "NaN or inf"),
        ([1.2, -0.2], "negative"),
        ([0.5, 0.4], "sums to 0.900000"),
        (["a", "b"], "not a numeric vector"),
    ]:
        with pytest.raises(ValueError, match=message):
            validate_posterior(bad, 2)


def test_oracle_is_marked_privileged():
    results = evaluate("oracle", TINY, seeds=(0,), progress=False)
    assert results.privileged and results.data["recognizer"]["privileged"] is True


def test_faults_are_recorded_and_the_run_finishes(tmp_path):
    factory = functools.partial(FaultyRecognizer, FaultyConfig())
    t0 = time.monotonic()
    results = evaluate(
        factory, TINY, seeds=(0,), problem_timeout=4.0, progress=False, out=tmp_path / "f.json"
    )
    assert time.monotonic() - t0 < 60
    statuses = [(r["status"], (r["failure"] or {}).get("kind")) for r in results.records]
    assert statuses == [
        ("ok", None),
        ("failed", "exception"),
        ("failed", "invalid_posterior"),
        ("failed", "timeout"),
    ]
    assert "boom in observe" in results.records[1]["failure"]["message"]
    assert "NaN" in results.records[2]["failure"]["message"]
    assert "problem_timeout" in results.records[3]["failure"]["message"]
    # no problem index in the message: one wording per kind, so the run's
    # summary groups the time-outs of many problems on one line
    assert results.records[3]["failure"]["message"].startswith("ran past problem_timeout=4 s")
    # Its cost: the phases that ended as the process metered them, the one it was
    # killed in with the wall seconds the parent saw (the process's meters are gone).
    killed = results.records[3]["phases"]
    phase = results.records[3]["failure"]["phase"]
    assert killed[phase]["wall_s"] >= 4.0 and killed[phase]["env_steps"] == 0
    assert "reset_problem" in killed and phase != "reset_problem"
    assert results.aggregates["n_failed"] == 3
    assert validate_results(tmp_path / "f.json") == []


class SlowWhenAsked(UniformRecognizer):
    """``uniform``, but every problem hangs while ``GDGR_TEST_HANG`` is set (children see it)."""

    name = "slow-when-asked"

    def reset_problem(self) -> None:
        super().reset_problem()
        if os.environ.get("GDGR_TEST_HANG"):
            time.sleep(600)


def test_a_resume_whose_replay_fails_stops_and_keeps_the_journal(tmp_path, monkeypatch):
    # Replaying finished problems rebuilds the recognizer's memory; where one
    # fails, the next problems would run with another memory than the run's.
    out = tmp_path / "r.json"
    finished = evaluate(SlowWhenAsked, TINY, seeds=(0,), out=out, progress=False)
    out.unlink()
    header = {"type": "header", "run_key": run_key_of(finished), "package": package_info()}
    kept = [{"type": "record", "record": r} for r in finished.records[:2]]
    journal_path(out).write_text("".join(json.dumps(line) + "\n" for line in [header, *kept]))
    before = journal_path(out).read_text()
    monkeypatch.setenv("GDGR_TEST_HANG", "1")
    with pytest.raises(RuntimeError, match="seed 0: replaying problem 0 to restore the recogn"):
        evaluate(SlowWhenAsked, TINY, (0,), out=out, resume=True, problem_timeout=2, progress=False)
    assert journal_path(out).read_text().startswith(before)  # nothing finished is lost
    monkeypatch.delenv("GDGR_TEST_HANG")
    resumed = evaluate(
        SlowWhenAsked, TINY, (0,), out=out, resume=True, problem_timeout=60, progress=False
    )
    assert resumed.comparable()["records"] == finished.comparable()["records"]


class ExitsOnce(UniformRecognizer):
    """``uniform`` that calls ``sys.exit(0)`` in its second problem, and keeps an inf state."""

    name = "exits-once"

    def __init__(self, config=None, seed: int = 0) -> None:
        super().__init__(config, seed)
        self.problems = 0

    def reset_problem(self) -> None:
        super().reset_problem()
        self.problems += 1

    def observe(self, step) -> None:
        if self.problems == 2:
            sys.exit(0)

    def get_state(self):
        return {"problems": self.problems, "bound": float("inf")}  # no JSON for the journal

    def set_state(self, state) -> None:
        self.problems = state["problems"]


def test_sys_exit_fails_its_problem_and_an_unsavable_state_is_replayed(tmp_path):
    results = evaluate(ExitsOnce, TINY, seeds=(0,), out=tmp_path / "x.json", progress=False)
    kinds = [(r["status"], (r["failure"] or {}).get("message", "")[:16]) for r in results.records]
    assert kinds == [("ok", ""), ("failed", "at observation 1"), ("ok", ""), ("ok", "")]
    assert "SystemExit: 0" in results.records[1]["failure"]["message"]
    # The journal took no inf state (the run would have stopped): a resume replays.
    assert validate_results(tmp_path / "x.json") == []


class StartsASearchAndHangs(UniformRecognizer):
    """``uniform`` whose first problem starts a long subprocess (a planner, say) and hangs."""

    name = "starts-a-search"

    def reset_problem(self) -> None:
        super().reset_problem()
        pid_file = os.environ.get("GDGR_TEST_PID_FILE")
        if pid_file and not Path(pid_file).exists():
            search = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
            Path(pid_file).write_text(str(search.pid))
            time.sleep(600)


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="reads /proc to find the process")
def test_a_timed_out_problem_takes_the_processes_it_started_with_it(tmp_path, monkeypatch):
    pid_file = tmp_path / "search.pid"
    monkeypatch.setenv("GDGR_TEST_PID_FILE", str(pid_file))
    results = evaluate(StartsASearchAndHangs, TINY, (0,), problem_timeout=2, progress=False)
    assert results.records[0]["failure"]["kind"] == "timeout"
    search = int(pid_file.read_text())
    deadline = time.monotonic() + 5
    while Path(f"/proc/{search}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)  # killed, then reaped by init
    assert not Path(f"/proc/{search}").exists(), "the recognizer's subprocess outlived its problem"


class DiesInGetState(UniformRecognizer):
    """``uniform`` whose process dies saving its state after the first problem."""

    name = "dies-in-get-state"

    def get_state(self):
        os._exit(9)

    def set_state(self, state) -> None:
        pass


def test_a_worker_dying_between_problems_is_named_so(tmp_path):
    out = tmp_path / "d.json"
    with pytest.raises(RuntimeError, match="died between problems, after problem 0 .*exit code 9"):
        evaluate(DiesInGetState, TINY, (0,), out=out, problem_timeout=30, progress=False)
    journal = journal_path(out).read_text()
    assert '"type":"record"' in journal  # the finished problem is kept for a resume
    # From the shell, the same words as an error line, exit 1, no traceback
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}"}
    cmd = [sys.executable, "-m", "gdgr_bench.cli", "run", "--suite", TINY, "--recognizer"]
    cmd += ["test_harness:DiesInGetState", "--seeds", "0", "--problem-timeout", "30"]
    cmd += ["--out", str(tmp_path / "cli.json"), "--no-progress"]
    shell = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert shell.returncode == 1 and "Traceback" not in shell.stderr
    assert "died between problems" in " ".join(shell.stderr.split())


def test_dying_process_is_a_crash_record():
    seq = get_suite(TINY).sequence(seed=0)
    config = FaultyConfig(("ok",), exit_on_goal=seq.problems[1].goal_names[0])
    assert [p.goal_names[0] for p in seq.problems].count(config.exit_on_goal) == 1
    factory = functools.partial(FaultyRecognizer, config)
    results = evaluate(factory, TINY, seeds=(0,), problem_timeout=60, progress=False)
    kinds = [(r["failure"] or {}).get("kind") for r in results.records]
    assert kinds == [None, "crash", None, None]
    assert "exit code 3" in results.records[1]["failure"]["message"]
    assert results.records[1]["failure"]["phase"] == "adapt_goals"


def test_fault_in_process_without_timeout():
    factory = functools.partial(FaultyRecognizer, FaultyConfig(("raise", "ok", "nan", "ok")))
    results = evaluate(factory, TINY, seeds=(0,), progress=False)
    assert [r["status"] for r in results.records] == ["failed", "ok", "failed", "ok"]


def test_workers_do_not_change_results():
    one = evaluate("proximity", TINY, seeds=(0, 1), workers=1, progress=False)
    two = evaluate("proximity", TINY, seeds=(0, 1), workers=2, progress=False)
    assert one.comparable() == two.comparable()


def _cli_run(out: Path, target: str, sleep: float) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}"}
    cmd = [
        sys.executable,
        "-m",
        "gdgr_bench.cli",
        "run",
        "--suite",
        TINY,
        "--recognizer",
        target,
        "--seeds",
        "0",
        "1",
        "--out",
        str(out),
        "--config",
        f"sleep={sleep}",
        "--no-progress",
    ]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.parametrize(
    "target", ["test_harness:MemoryRecognizer", "test_harness:StatefulRecognizer"]
)
def test_sigkill_then_resume_equals_uninterrupted(tmp_path, target):
    out = tmp_path / "run.json"
    proc = _cli_run(out, target, sleep=0.04)
    journal = journal_path(out)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if journal.exists() and journal.read_text().count('"type":"record"') >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists(), "the run finished before it was killed"
    text = journal.read_text()
    done = text.count('"type":"record"')
    assert 3 <= done < 8
    assert ('"type":"state"' in text) == ("Stateful" in target)
    with open(journal, "a") as fh:  # a torn line, as if killed mid-write
        fh.write('{"type":"record","rec')
    resumed = evaluate(
        target,
        TINY,
        seeds=(0, 1),
        out=out,
        resume=True,
        progress=False,
        config_overrides={"sleep": "0.04"},
    )
    fresh = evaluate(target, TINY, seeds=(0, 1), progress=False, config_overrides={"sleep": "0"})
    a, b = resumed.comparable(), fresh.comparable()
    a["recognizer"]["config"] = b["recognizer"]["config"] = None
    a["recognizer"]["config_overrides"] = b["recognizer"]["config_overrides"] = None
    assert a == b
    assert resumed.data["run"]["resumed"] is True
    assert validate_results(out) == []
    # resuming a finished run just loads it
    again = evaluate(
        target,
        TINY,
        seeds=(0, 1),
        out=out,
        resume=True,
        progress=False,
        config_overrides={"sleep": "0.04"},
    )
    assert again.comparable() == resumed.comparable()


def test_a_fresh_run_refuses_to_lose_finished_work(tmp_path):
    out = tmp_path / "r.json"
    journal_path(out).write_text(
        json.dumps({"type": "header", "run_key": {}})
        + "\n"
        + json.dumps({"type": "record", "record": {"seed": 0, "index": 0}})
        + "\n"
    )
    before = journal_path(out).read_bytes()
    with pytest.raises(ValueError, match="holds 1 finished problem"):
        evaluate("uniform", TINY, out=out, progress=False)
    assert journal_path(out).read_bytes() == before  # nothing lost
    evaluate("uniform", TINY, out=out, progress=False, overwrite=True)
    assert not journal_path(out).exists()
    # rerunning the same run remakes its file; another run's file is refused
    evaluate("uniform", TINY, out=out, progress=False)
    with pytest.raises(ValueError, match="results of another run"):
        evaluate("uniform", TINY, seeds=(1,), out=out, progress=False)
    with pytest.raises(ValueError, match="results of another run"):
        evaluate("proximity", TINY, out=out, progress=False)
    assert load_results(out)["recognizer"]["name"] == "uniform"
    evaluate("proximity", TINY, out=out, progress=False, overwrite=True)
    assert load_results(out)["recognizer"]["name"] == "proximity"
    with pytest.raises(ValueError, match="is a folder"):  # before the run, not after it
        evaluate("proximity", TINY, out=tmp_path, progress=False, overwrite=True)
    assert not journal_path(tmp_path).exists()


def test_a_problem_timeout_is_a_finite_positive_number():
    for bad in (0, -1.0, float("inf"), float("nan")):  # inf: the results file could not hold it
        with pytest.raises(ValueError, match="problem_timeout must be a finite number > 0"):
            evaluate("uniform", TINY, problem_timeout=bad, progress=False)


def test_resume_refuses_a_different_run(tmp_path):
    out = tmp_path / "r.json"
    journal_path(out).write_text(
        json.dumps({"type": "header", "run_key": {"suite_id": "other"}}) + "\n"
    )
    with pytest.raises(ValueError, match="different run"):
        evaluate("uniform", TINY, out=out, resume=True, progress=False)
    # the field that differs, by its path, not two whole configs to compare by eye
    evaluate("proximity", TINY, out=out, progress=False, overwrite=True)
    header = {"type": "header", "run_key": _run_key_of_file(out), "problem_timeout": None}
    header["run_key"]["recognizer"]["config"]["temperature"] = 0.25
    journal_path(out).write_text(json.dumps(header) + "\n")
    with pytest.raises(
        ValueError, match=r"recognizer\.config\.temperature: 0\.25 there, 1\.0 here"
    ):
        evaluate("proximity", TINY, out=out, resume=True, progress=False)


def _run_key_of_file(out: Path) -> dict:
    from gdgr_bench.harness.evaluate import run_key_of
    from gdgr_bench.harness.results import Results

    return run_key_of(Results.load(out))


def test_a_resume_keeps_the_interrupted_runs_time_out_and_an_empty_journal_starts_afresh(tmp_path):
    out = tmp_path / "r.json"
    evaluate("uniform", TINY, out=out, progress=False, problem_timeout=30)
    header = {"type": "header", "run_key": _run_key_of_file(out), "problem_timeout": 30}
    out.unlink()
    journal_path(out).write_text(json.dumps(header) + "\n")
    with pytest.raises(ValueError, match="problem_timeout=30, and this one has None"):
        evaluate("uniform", TINY, out=out, resume=True, progress=False)
    # killed while its header was written: a torn line, cut off, leaves nothing
    journal_path(out).write_text('{"type": "hea')
    resumed = evaluate("uniform", TINY, out=out, resume=True, progress=False)
    assert resumed.aggregates["n_problems"] == 4 and not journal_path(out).exists()


def test_a_damaged_journal_line_is_named(tmp_path):
    out = tmp_path / "r.json"
    header = json.dumps({"type": "header", "run_key": {"suite_id": TINY}}).encode()
    for damage in (b'{"type": "rec', b"7", b"{}", b'{"type": "record"}', b'{"type": "\xff"}'):
        journal_path(out).write_bytes(header + b"\n" + damage + b"\n")
        with pytest.raises(ValueError, match=r"\.journal\.jsonl, line 2: not a journal entry"):
            evaluate("uniform", TINY, out=out, resume=True, progress=False)


def test_a_run_from_before_the_actor_was_recorded_resumes_and_reruns(tmp_path):
    out = tmp_path / "r.json"
    finished = evaluate("uniform", TINY, seeds=(0,), out=out, progress=False)
    old = load_results(out)
    del old["suite"]["actor"]
    out.write_text(json.dumps(old))
    assert evaluate("uniform", TINY, seeds=(0,), out=out, resume=True, progress=False)
    evaluate("uniform", TINY, seeds=(0,), out=out, progress=False)  # remade, not refused
    out.unlink()
    key = {k: v for k, v in run_key_of(finished).items() if k != "actor"}
    lines = [{"type": "header", "run_key": key, "package": package_info()}]
    lines += [{"type": "record", "record": r} for r in finished.records[:2]]
    journal_path(out).write_text("".join(json.dumps(line) + "\n" for line in lines))
    resumed = evaluate("uniform", TINY, seeds=(0,), out=out, resume=True, progress=False)
    assert resumed.comparable()["records"] == finished.comparable()["records"]
    assert resumed.data["suite"]["actor"] == get_suite(TINY).actor_fingerprint


def test_resume_refuses_another_actors_run(tmp_path):
    out = tmp_path / "r.json"
    evaluate("uniform", TINY, out=out, progress=False)
    data = load_results(out)
    data["suite"]["actor"] = "another-actor"  # the same suite spec, other trajectories
    out.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="different run \\(actor: 'another-actor' there"):
        evaluate("uniform", TINY, out=out, resume=True, progress=False)


@pytest.fixture(scope="module")
def uniform_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("res") / "uniform.json"
    evaluate("uniform", TINY, seeds=(0,), out=out, progress=False)
    return out


def test_tampered_aggregate_is_named(uniform_file):
    data = load_results(uniform_file)
    data["aggregates"]["overall"]["f1"]["mean"] = 0.99
    data["aggregates"]["groups"]["obs=0.3|goals=2|noise=0"]["accuracy"]["low"] = 0.5
    errors = validate_results(data)
    assert any(e.startswith("aggregates.overall.f1.mean:") for e in errors), errors
    assert any('groups["obs=0.3|goals=2|noise=0"].accuracy.low' in e for e in errors), errors


def test_the_quick_check_catches_every_point_value_a_table_shows(uniform_file, tmp_path):
    data = load_results(uniform_file)
    assert quick_check(data) == []
    data["aggregates"]["overall"]["f1"]["mean"] = 0.999  # the grid suites' headline
    assert quick_check(data)[0].startswith("aggregates.overall.f1.mean: recorded 0.999")
    data = load_results(uniform_file)
    cell = next(iter(data["aggregates"]["groups"]))
    data["aggregates"]["groups"][cell]["accuracy"]["mean"] = 0.999
    assert quick_check(data)[0].startswith(f'aggregates.groups["{cell}"].accuracy.mean')
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 5000 + "]" * 5000)
    with pytest.raises(ValueError, match="nested too deeply"):
        load_results(deep)


def test_quick_check_names_a_wrong_type_a_table_reads(uniform_file):
    data = load_results(uniform_file)
    data["aggregates"]["cost"] = None  # report and plot read it: a TypeError there
    data["recognizer"]["name"] = 5
    assert quick_check(data) == [
        "recognizer.name: is not a JSON string",
        "aggregates.cost: is not a JSON object",
    ]


def test_tampered_record_and_schema_errors(uniform_file):
    data = load_results(uniform_file)
    data["records"][0]["guess"] = 1 - data["records"][0]["guess"]
    assert validate_results(data)[0].startswith("records[0].guess: ")
    assert quick_check(data)[0].startswith("records[0].guess: ")  # report, plot, compare
    data["records"][0]["guesses"][-1] = data["records"][0]["guess"]
    data["records"][0]["posteriors"][-1] = data["records"][0]["final_posterior"] = [
        float(i == data["records"][0]["guess"]) for i in range(len(data["records"][0]["goals"]))
    ]
    assert any(e.startswith("aggregates.") for e in validate_results(data))
    data = load_results(uniform_file)
    del data["records"][2]["status"]
    errors = validate_results(data)
    assert errors and errors[0].startswith("records[2]")
    data = load_results(uniform_file)
    data["suite"]["content_hash"] = "0" * 16
    assert any(e.startswith("suite.content_hash") for e in validate_results(data))
    data = load_results(uniform_file)
    assert data["suite"]["actor"] == get_suite(data["suite"]["id"]).actor_fingerprint
    data["suite"]["actor"] = "another-actor"  # the same spec, other trajectories
    assert [e for e in validate_results(data) if e.startswith("suite.actor")] == [
        f"suite.actor: the records were observed from actor 'another-actor', but the "
        f"installed suite {data['suite']['id']!r} rolls its trajectories out with "
        f"{get_suite(data['suite']['id']).actor_fingerprint!r}: other observations, so not "
        "the installed suite's problems"
    ]
    del data["suite"]["actor"]  # a file made before the field was recorded
    assert validate_results(data) == []
    data = load_results(uniform_file)
    data["records"][0]["failure"] = {"phase": "inference", "kind": "exception", "message": "x"}
    assert validate_results(data)[0].startswith("records[0].failure: {'phase': 'inference'")
    data = load_results(uniform_file)
    data["records"][1]["index"] = float(data["records"][1]["index"])  # JSON Schema's integer
    data["hardware"]["torch_threads"] = 1.0
    assert validate_results(data) == [
        "hardware.torch_threads: 1.0 is not an integer (a float)",
        "records[1].index: 1.0 is not an integer (a float)",
    ]
    data = load_results(uniform_file)
    data["records"] = []  # the aggregates could not even be recomputed
    assert (
        validate_results(data)
        == quick_check(data)
        == ["records: empty; a results file holds at least one problem's record"]
    )


def test_load_results_rejects_big_and_non_json(tmp_path):
    big = tmp_path / "big.json"
    with open(big, "wb") as fh:
        fh.truncate(MAX_RESULTS_BYTES + 1)  # sparse: no disk used
    with pytest.raises(ValueError, match="MiB"):
        load_results(big)
    bad = tmp_path / "bad.json"
    bad.write_bytes(b"\x89PNG not json")
    with pytest.raises(ValueError, match="not a JSON"):
        load_results(bad)
    assert validate_results(bad)[0].startswith("(file)")


def test_save_is_atomic(uniform_file, tmp_path):
    good = Results(load_results(uniform_file))
    target = tmp_path / "keep.json"
    good.save(target)
    broken = Results({**good.data, "aggregates": {"x": float("nan")}})
    with pytest.raises(ValueError):
        broken.save(target)
    assert load_results(target) == good.data
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.json"]


class FailsInOneDomain(UniformRecognizer):
    """Uniform, but its adapt_domain raises in one domain; logs every adaptation."""

    def __init__(self, failing_domain: str) -> None:
        super().__init__()
        self.failing_domain = failing_domain
        self.calls: list[tuple[str, object]] = []

    def adapt_domain(self, domain, budget):
        self.calls.append(("domain", domain.domain_id))
        if domain.domain_id == self.failing_domain:
            raise RuntimeError("cannot adapt here")
        super().adapt_domain(domain, budget)

    def adapt_goals(self, goals, budget):
        self.calls.append(("goals", tuple(g.name for g in goals)))
        super().adapt_goals(goals, budget)


def test_a_failed_adaptation_is_done_again_by_the_next_problem():
    # A recognizer whose adapt_domain raised may be half-switched to the new
    # domain: the next problem adapts it again, even back to the domain it had.
    from gdgr_bench.harness.loop import SeedRunner

    seq = get_suite("gdgr/minigrid-dynamic-v0").sequence(seed=0, progress=False)
    picked = (0, 8, 1)  # domain A, domain B, A again with problem 0's goals
    seq = replace(
        seq,
        problems=tuple(seq.problems[i] for i in picked),
        keys=tuple(seq.keys[i] for i in picked),
        specs=tuple(seq.specs[i] for i in picked),
    )
    a, b = (seq.problems[i].domain.domain_id for i in (0, 1))
    goals_a = seq.problems[0].goal_names
    assert a != b and seq.problems[2].domain.domain_id == a
    assert seq.problems[2].goal_names == goals_a
    rec = FailsInOneDomain(failing_domain=b)
    runner = SeedRunner(rec, seq, lambda _message: None)
    records = [runner.run_problem(p, k, s) for p, k, s in seq]
    assert [r["status"] for r in records] == ["ok", "failed", "ok"]
    assert records[1]["failure"]["phase"] == "adapt_domain"
    assert rec.calls == [
        ("domain", a),
        ("goals", goals_a),
        ("domain", b),
        ("domain", a),
        ("goals", goals_a),
    ]


class BindFails(UniformRecognizer):
    """A privileged recognizer whose bind_problem raises on problem 1."""

    name = "bind-fails"
    privileged = True

    def bind_problem(self, problem) -> None:
        if problem.index == 1:
            raise RuntimeError("boom in bind_problem")


def test_a_failing_bind_problem_is_a_failure_record_and_the_run_goes_on():
    results = evaluate(BindFails, TINY, seeds=(0,), progress=False)
    statuses = [(r["status"], (r["failure"] or {}).get("phase")) for r in results.records]
    assert statuses == [("ok", None), ("failed", "bind_problem"), ("ok", None), ("ok", None)]
    assert "boom in bind_problem" in results.records[1]["failure"]["message"]


def test_a_saved_state_comes_back_with_its_types_or_is_not_saved():
    from collections import OrderedDict

    from gdgr_bench.harness.loop import SeedRunner, from_jsonable, same_state, to_jsonable

    # a float32 that came back a Python float computed otherwise after a resume
    state = {"w": np.float32(0.1), "n": np.int64(3), "cells": ((1, 2), (3, 4)), "a": np.ones(2)}
    state["mean"] = np.mean([1.0, 2.0])  # np.float64, a float subclass
    back = from_jsonable(json.loads(json.dumps(to_jsonable(state))))
    assert same_state(back, state) and type(back["w"]) is np.float32
    assert type(back["mean"]) is np.float64
    assert back["cells"] == ((1, 2), (3, 4)) and not same_state([1, 2], (1, 2))

    class Holding:
        name = "holding"

        def __init__(self, state):
            self.state = state

        def get_state(self):
            return self.state

        def set_state(self, state):
            self.state = state

    sequence = get_suite(TINY).sequence(seed=0, progress=False)
    assert SeedRunner(Holding(state), sequence, lambda m: None).save_state() is not None
    # an OrderedDict would come back a dict: the resume replays instead
    lossy = OrderedDict(w=1.0)
    assert SeedRunner(Holding(lossy), sequence, lambda m: None).save_state() is None


def test_a_second_run_on_the_same_out_is_refused_while_the_first_holds_it(tmp_path):
    import fcntl

    out = tmp_path / "r.json"
    lock = tmp_path / "r.json.lock"
    # Two runs on one --out emptied each other's journal and the last to end
    # wrote its file over the other's; a run holds <out>.lock while it runs.
    with open(lock, "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(ValueError, match="another run is writing .*r.json"):
            evaluate("uniform", TINY, out=out, progress=False)
        assert not out.exists() and not journal_path(out).exists()
    evaluate("uniform", TINY, out=out, progress=False)  # the lock dies with its holder
    assert out.exists() and not lock.exists()


def test_the_processes_a_workers_recognizer_left_are_gone_when_the_run_ends(tmp_path):
    # They lived on, reparented to init, after a normal end of a run with workers.
    evaluate(LeavingRecognizer, TINY, seeds=(0, 1), workers=2, progress=False)
    time.sleep(0.5)
    assert _left_behind() == []


@pytest.mark.parametrize(("workers", "caller"), [(1, "cli"), (2, "cli"), (1, "python")])
def test_sigterm_ends_a_run_as_ctrl_c_does_and_takes_the_workers_with_it(tmp_path, workers, caller):
    # In-process (workers 1, the default) the SystemExit it raised was caught
    # by the phase it landed in: a failed problem, and the run went on.
    out = tmp_path / "run.json"
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}"}
    if caller == "cli":
        cmd = [sys.executable, "-m", "gdgr_bench.cli", "run", "--suite", TINY, "--recognizer"]
        cmd += ["test_harness:MemoryRecognizer", "--seeds", "0", "1", "--workers", str(workers)]
        cmd += ["--out", str(out), "--config", "sleep=0.2", "--no-progress"]
    else:  # a script of one's own: it exits as the signal would, no traceback
        script = (
            "from gdgr_bench.harness import evaluate\n"
            f"evaluate('test_harness:MemoryRecognizer', {TINY!r}, seeds=(0, 1), out={str(out)!r},"
            " config_overrides={'sleep': 0.2}, progress=False)\n"
        )
        cmd = [sys.executable, "-c", script]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    journal = journal_path(out)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and '"type":"record"' not in (
        journal.read_text() if journal.exists() else ""
    ):
        time.sleep(0.05)
    children = sorted(_procs.children(proc.pid))
    assert bool(children) == (workers > 1), "the run's worker processes"
    proc.send_signal(signal.SIGTERM)
    # communicate, not read: a process left holding the pipe fails it, not hangs it
    said = proc.communicate(timeout=30)[1].decode()
    assert proc.returncode == 128 + signal.SIGTERM
    assert "Traceback" not in said, said
    if caller == "cli":
        assert "--resume goes on from them" in " ".join(said.split())
    time.sleep(0.5)
    assert [pid for pid in children if _procs.running(pid)] == [], (
        "SIGTERM left the workers running"
    )
    assert journal.exists() and not out.exists()  # the finished problems kept, to resume
    assert '"status":"failed"' not in journal.read_text()  # no problem failed of it


def test_a_slow_parent_times_no_problem_out(tmp_path, monkeypatch):
    import importlib

    evaluate_module = importlib.import_module("gdgr_bench.harness.evaluate")  # the module

    # A journal on a slow disk: each record's write takes longer than the
    # time-out. The records the workers sent meanwhile waited unread in the
    # pipe, and the problem after them was judged timed out and killed.
    write = evaluate_module._Journal.write

    def slow(self, entry):
        write(self, entry)
        if entry.get("type") == "record":
            time.sleep(0.6)

    monkeypatch.setattr(evaluate_module._Journal, "write", slow)
    results = evaluate(
        "uniform",
        TINY,
        seeds=(0, 1),
        workers=2,
        problem_timeout=0.5,
        out=tmp_path / "r.json",
        progress=False,
    )
    assert [r["status"] for r in results.records] == ["ok"] * len(results.records)


class _Unreadable:
    """A posterior whose array conversion raises: not a ValueError."""

    def __array__(self, dtype=None, copy=None):
        raise ZeroDivisionError("no array here")


class OddPosteriorRecognizer(UniformRecognizer):
    name = "odd-posterior"

    def posterior(self):
        return _Unreadable()


class RaisingCountRecognizer(UniformRecognizer):
    name = "raising-count"

    @property
    def grad_updates(self) -> int:
        raise RuntimeError("no count")


class NoResetRecognizer(UniformRecognizer):
    name = "no-reset"

    def __getattribute__(self, name):
        if name == "reset_problem":
            raise AttributeError(name)
        return super().__getattribute__(name)


def test_faults_outside_the_calls_fail_their_problem_not_the_run():
    # Each ended the whole run with a traceback: a posterior whose conversion
    # raised other than ValueError, a grad_updates that raised (read in every
    # phase's cleanup), a recognizer without reset_problem.
    odd = evaluate(OddPosteriorRecognizer, TINY, progress=False)
    assert {r["failure"]["kind"] for r in odd.records} == {"invalid_posterior"}
    assert "ZeroDivisionError: no array here" in odd.records[0]["failure"]["message"]
    counted = evaluate(RaisingCountRecognizer, TINY, progress=False)
    assert counted.aggregates["n_failed"] == 0
    assert all(p["grad_updates"] is None for r in counted.records for p in r["phases"].values())
    unreset = evaluate(NoResetRecognizer, TINY, progress=False)
    assert {r["failure"]["phase"] for r in unreset.records} == {"reset_problem"}


def test_the_lock_goes_with_its_run_even_when_its_file_cannot_be_removed(tmp_path, monkeypatch):
    out = tmp_path / "r.json"
    unlink = Path.unlink

    def refuse(self, missing_ok=False):
        if self.name.endswith(".lock"):
            raise PermissionError(13, "Permission denied")
        return unlink(self, missing_ok=missing_ok)

    monkeypatch.setattr(Path, "unlink", refuse)
    evaluate("uniform", TINY, out=out, progress=False)  # its results written, it succeeds
    monkeypatch.undo()
    assert out.exists() and out.with_name("r.json.lock").exists()  # harmless, left behind
    # the descriptor, and the lock with it, was closed: a second run in this
    # process (a notebook's) is not refused as "another run"
    evaluate("uniform", TINY, out=out, progress=False, overwrite=True)
    assert not out.with_name("r.json.lock").exists()


def test_a_second_sigterm_does_not_cut_the_cleanup_short(tmp_path):
    # systemd, Slurm and `kill` run twice send another: it landed in the
    # workers' two-second wait and skipped the kills of their groups.
    out = tmp_path / "run.json"
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'tests'}"}
    cmd = [sys.executable, "-m", "gdgr_bench.cli", "run", "--suite", TINY, "--recognizer"]
    cmd += ["test_harness:LeavingRecognizer", "--seeds", "0", "1", "--workers", "2"]
    cmd += ["--out", str(out), "--config", "sleep=0.2", "--no-progress"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(_left_behind()) < 2:
        time.sleep(0.05)
    assert _left_behind(), "the recognizer started its processes"
    proc.send_signal(signal.SIGTERM)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM
    time.sleep(0.5)
    assert _left_behind() == []
