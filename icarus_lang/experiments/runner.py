"""Running an experiment's jobs: in parallel on a local process pool, or on a Ray cluster.

Each run is independent and fixed by its seed, so whichever backend runs it
the result is the same. A finished run is written to ``runs/<name>.json``
atomically as soon as it ends; rerunning the same experiment skips the runs
already saved. A run that fails is reported with its seed and error; the
others still finish and are saved.

Interrupted (Ctrl-C, or an exception in the caller), the local pool drops
its queued runs and stops the running ones at once; only finished runs are
on disk. Pool workers ignore Ctrl-C (the parent decides) and exit by
themselves when their parent dies (``kill -9``), so none is left orphaned.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from ..config import as_json
from ..errors import IcarusError
from ..heap import settled
from ..models import write_atomically
from .protocol import Job

BACKENDS = ("local", "ray")
WATCHDOG_SECONDS = 0.5  # how often a pool worker checks that its parent is still alive


def run_job(job: Job, root: str = ".") -> dict:
    """Run one job (train a driver, or drive a fixed policy); return its metrics (runs in a worker process).

    Besides the behaviour metrics, every run records the mean of each reward feature over the window
    (``feature_means``): the reward is linear in them, so any table's window reward follows from them.
    """
    from ..freeway.features import FEATURES
    from ..rewards import load_reward
    from .worlds import build_world

    settings, learner = job_settings(job, root)
    read = _fingerprint(job, root, settings, learner)  # before training: a file edited meanwhile must not pass
    base = Path(root)
    cycles, window = job.cycles, min(job.window, job.cycles)
    started = time.perf_counter()
    if job.policy:
        drive, reward = _fixed_drive(job, base, settings, cycles - window), None
    else:
        from ..freeway.train import Training

        reward = load_reward(base / job.reward, FEATURES)
        # An experiment keeps metrics, not diagnostics.
        drive = Training(base / job.plan, reward=reward, freeway=settings, learner=learner, seed=job.seed,
                         cycles=cycles, window=window, diagnostics=None,
                         world=build_world(job.world, settings, job.seed)).drive
    with settled():
        means = feature_means(drive.step, cycles, window)
    seconds = time.perf_counter() - started
    result = {"job": job.to_json(), "inputs": read, "metrics": drive.metrics.summary(), "feature_means": means,
              "seconds": seconds}
    if reward is not None:
        from .policies import window_reward

        result.update(weights=dict(reward.weights), window_reward=window_reward(reward.weights, means),
                      reward_mean=drive.reward_sum / max(drive.cycle, 1))
    return result


def feature_means(step: Callable, cycles: int, window: int) -> dict[str, float]:
    """Run ``step()`` (returning a Step) ``cycles`` times; each reward feature's mean over the last ``window``."""
    from ..freeway.features import FEATURES

    sums = dict.fromkeys(FEATURES, 0.0)
    for cycle in range(cycles):
        features = step().features
        if cycle >= cycles - window:
            for name in sums:
                sums[name] += features[name]
    return {name: total / max(window, 1) for name, total in sums.items()}


def _fixed_drive(job: Job, base: Path, settings, record_from: int):
    """A fixed policy driving the world exactly as a trained run of the same seed starts it."""
    from .. import load
    from ..freeway.run import Drive
    from .policies import chooser
    from .worlds import build_world

    world = build_world(job.world, settings, job.seed)  # as a trained run of the seed builds it
    program = load(base / job.plan, world.vocabulary)
    return Drive(program, world, chooser=chooser(job.policy, job.seed), record_from=record_from)


def job_settings(job: Job, root: str):
    """The freeway and learner settings a job runs with: its config file over the code's defaults."""
    from ..freeway.run import parse_density
    from ..settings import load_settings

    settings = load_settings(Path(root) / job.config if job.config else None)
    return settings.freeway_at(parse_density(job.density)), settings.learner


def inputs(job: Job, root: str = ".") -> dict[str, str]:
    """What a run depends on besides its job, so that a saved run is reused only while it is unchanged.

    The SHA-256 of the files it reads, of the settings in force (a new
    default in the code counts, not only an edited config), the package's
    version and the versions of the interpreter's, the learner's and the
    world's rules (``BEHAVIOUR`` in ``interpreter.py``, ``learning/sharsha.py``,
    ``freeway/world.py`` and ``sumo/world.py``: other code is not
    fingerprinted, so that a refactor keeps saved runs).
    """
    return _fingerprint(job, root, *job_settings(job, root))


def code_inputs() -> dict[str, str]:
    """What every run's fingerprint holds of the code: the package's version, the interpreter's and the
    learner's rules'."""
    from .. import __version__
    from ..interpreter import BEHAVIOUR as INTERPRETER_BEHAVIOUR
    from ..learning.sharsha import BEHAVIOUR as LEARNER_BEHAVIOUR

    return {"version": __version__, "interpreter_behaviour": str(INTERPRETER_BEHAVIOUR),
            "learner_behaviour": str(LEARNER_BEHAVIOUR)}


def _fingerprint(job: Job, root: str, settings, learner) -> dict[str, str]:
    from ..models import file_sha256
    from .worlds import world_inputs

    base = Path(root)
    files = {"plan": job.plan, "reward": job.reward, "config": job.config}
    found = {name: file_sha256(base / path) for name, path in files.items() if path}
    text = json.dumps({"freeway": as_json(settings), "learner": as_json(learner)}, sort_keys=True)
    found["settings"] = hashlib.sha256(text.encode()).hexdigest()
    return {**found, **code_inputs(), **world_inputs(job.world, settings)}


@dataclass
class Failure:
    job: Job
    error: str
    detail: str = ""


@dataclass
class Outcome:
    """What an experiment produced: every saved result, the runs that failed, and which were new."""

    results: list[dict] = field(default_factory=list)
    failures: list[Failure] = field(default_factory=list)
    ran: int = 0
    reused: int = 0


def result_path(out: Path, job: Job) -> Path:
    return out / "runs" / f"{job.name}.json"


def write_json(path: Path, data) -> None:
    """Atomically: a crash mid-write never leaves a half-written result."""
    write_atomically(path, json.dumps(data, indent=1, allow_nan=False))


def write_text(path: Path, text: str) -> None:
    write_atomically(path, text)


def split_saved(jobs: list, path_of: Callable, inputs_of: Callable) -> tuple[Outcome, list]:
    """The results saved already for these jobs (``read_saved``), as an Outcome, and the jobs still to run."""
    outcome, pending = Outcome(), []
    for job in jobs:
        saved = read_saved(path_of(job), job.to_json(), lambda: inputs_of(job))  # called at once, in this turn of the loop
        if saved is not None:
            outcome.results.append(saved)
            outcome.reused += 1
        else:
            pending.append(job)
    return outcome, pending


def recording(outcome: Outcome, path_of: Callable, on_done: Callable | None = None) -> Callable:
    """A pool's ``finish(job, result, failure)``: a result saved at its path and kept, a failure kept, and
    ``on_done`` told of either."""
    def finish(job, result, failure: Failure | None):
        if failure is None:
            write_json(path_of(job), result)
            outcome.results.append(result)
            outcome.ran += 1
        else:
            outcome.failures.append(failure)
        if on_done:
            on_done(job, result, failure)
    return finish


def run_jobs(jobs: list[Job], out: Path, root: str = ".", workers: int | None = None, backend: str = "local",
             address: str | None = None, on_done: Callable[[Job, dict | None, Failure | None], None] | None = None
             ) -> Outcome:
    """Run every job not yet saved under ``out``; return all results (saved and new) and failures."""
    def path_of(job):
        return result_path(out, job)

    outcome, pending = split_saved(jobs, path_of, lambda job: inputs(job, root))
    if not pending:
        return _in_protocol_order(outcome, jobs)
    finish = recording(outcome, path_of, on_done)
    if backend == "ray":
        _run_ray(pending, root, address, finish)
    elif backend == "local":
        run_local(pending, root, workers, finish)
    else:
        raise IcarusError(f"unknown backend {backend!r}; expected {' or '.join(BACKENDS)}")
    return _in_protocol_order(outcome, jobs)


def _in_protocol_order(outcome: Outcome, jobs: list[Job]) -> Outcome:
    """Results in the order of the jobs (drivers as the protocol lists them), not of completion."""
    order = {job.name: i for i, job in enumerate(jobs)}
    outcome.results.sort(key=lambda r: order.get(Job.from_json(r["job"]).name, len(order)))
    return outcome


def read_saved(path: Path, job: dict, current_inputs: Callable[[], dict]) -> dict | None:
    """A saved result, if it is one for exactly this job (same cycles, seed...) and unchanged files."""
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, RecursionError):  # not JSON, not UTF-8, a 4,300-digit number, nested too deeply: run it again
        return None
    if not isinstance(saved, dict) or saved.get("job") != job:
        return None
    try:
        current = current_inputs()
    except (OSError, IcarusError):  # a file is missing or wrong: run it, and let the run report the error
        return None
    return saved if saved.get("inputs") == current else None


def run_local(pending: list, root: str, workers: int | None, finish, run=None) -> None:
    """Each job through ``run(job, root)`` (default: :func:`run_job`, a freeway run), on a pool of ``workers``
    processes; ``finish(job, result, failure)`` as each ends."""
    workers = min(workers or os.cpu_count() or 1, len(pending))
    if workers == 1:
        for job in pending:
            finish(job, *_guarded(job, root, run))
        return
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_start, initargs=(os.getpid(),),
                               mp_context=_start_method())
    try:
        futures = {pool.submit(_guarded, job, root, run): job for job in pending}
        for future in as_completed(futures):
            finish(futures[future], *future.result())
    except BaseException:
        _stop(pool)  # waiting would run every queued job to its end only to discard it
        raise
    pool.shutdown()


def _start_method():
    """Fork on Linux, whichever Python: its workers are this process's children, so the CPU time the command
    reports (``cli/progress.Stopwatch``, which reads os.times) counts them; under forkserver, Python 3.14's
    default, they would be the fork server's and go uncounted. Results do not depend on it: an experiment
    gave the same claims under fork, forkserver and spawn. Python 3.12+ warns of fork in a process with
    threads (the progress bar's); a worker never prints, so it never takes the console's lock the thread may
    have held. Elsewhere (macOS, Windows), the platform's default."""
    return multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None


class _Terminated(BaseException):
    """SIGTERM in a pool worker, raised in the run under way: its ``with`` blocks clean up on the way out
    (a SUMO world's temporary files, while netconvert and SUMO read them), then the worker exits."""


_running = False  # in a pool worker: a run is under way


def _on_terminate(signum, frame) -> None:
    if _running:
        raise _Terminated
    os._exit(128 + signum)


def _worker_start(parent: int) -> None:
    """In each pool worker: leave Ctrl-C to the parent, end the run under way cleanly when the parent
    terminates the worker, and exit as soon as the parent is gone."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_terminate)
    first = os.getppid()

    def orphaned() -> bool:
        if os.getppid() != first:  # reparented: the process that started this one has died
            return True
        if os.name != "posix":  # os.kill(pid, 0) would terminate the process on Windows
            return False
        try:
            os.kill(parent, 0)  # also covers a parent that died before this worker started
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False

    def watch() -> None:
        while not orphaned():
            time.sleep(WATCHDOG_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _stop(pool: ProcessPoolExecutor) -> None:
    """Drop the queued jobs and end the running ones now (Python 3.14 has pool.terminate_workers)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)  # shutdown() forgets it
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(5)
        if process.is_alive():
            process.kill()
            process.join(5)
    # Let the pool's manager thread finish closing its wakeup pipe now: on Python 3.11, interpreter exit
    # otherwise races it and can write to the closed pipe ("Bad file descriptor" at shutdown).
    if manager is not None:
        manager.join(5)


def _guarded(job: Job, root: str, run=None):
    """(result, None) or (None, Failure): one run's failure must not stop the others."""
    global _running
    try:
        _running = True
        return (run or run_job)(job, root), None
    except Exception as error:  # any failure of a run is reported with its seed, not raised
        return None, Failure(job, f"{type(error).__name__}: {error}", traceback.format_exc())
    except _Terminated:  # the pool's loop would catch it and wait for the next job
        os._exit(128 + signal.SIGTERM)
    finally:
        _running = False


@lru_cache(maxsize=1)
def code_identity() -> dict[str, str]:
    """The version and SHA-256 of the icarus_lang code this process imported (its .py files and grammar)."""
    from .. import __file__ as package_file
    from .. import __version__
    from ..parser import _grammar_text

    return {"version": __version__, "digest": package_digest(Path(package_file).parent, _grammar_text())}


def package_digest(package: Path, grammar: str) -> str:
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        if "__pycache__" not in path.parts:
            digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(grammar.encode())
    return digest.hexdigest()


def same_code(driver: dict[str, str], worker: dict[str, str]) -> None:
    """Refuse results made by other code than this command's (a checkout pulled but not reinstalled)."""
    if driver != worker:
        raise IcarusError(
            f"the Ray workers run other icarus_lang code (version {worker['version']}, digest {worker['digest'][:12]}) "
            f"than this command (version {driver['version']}, digest {driver['digest'][:12]}): reinstall the "
            "package (pip install .) where the workers run, or start Ray from a folder that is not an older "
            "checkout; no result of theirs was saved")


def _guarded_on_ray(job: Job, root: str):
    return code_identity(), *_guarded(job, root)


@contextmanager
def ray_session(address: str | None) -> Iterator[int]:
    """Ray, started here (or joined at ``address``) unless already running; yields the cluster's CPUs."""
    try:
        import ray
    except ImportError:
        raise IcarusError("the ray backend needs Ray: pip install 'icarus-lang[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 runtime_env={"working_dir": None} if address is None else None)
    try:
        yield max(1, int(ray.cluster_resources().get("CPU", 1)))
    finally:
        if started_here:
            ray.shutdown()


def _run_ray(pending: list[Job], root: str, address: str | None, finish) -> None:
    with ray_session(address):  # first: without Ray installed it says how to install it
        import ray

        remote = ray.remote(_guarded_on_ray)
        root = str(Path(root).resolve())
        refs = {remote.remote(job, root): job for job in pending}
        waiting = list(refs)
        try:
            while waiting:
                done, waiting = ray.wait(waiting, num_returns=1)
                for ref in done:
                    worker, result, failure = ray.get(ref)
                    same_code(code_identity(), worker)
                    finish(refs[ref], result, failure)
        except BaseException:
            for ref in waiting:
                ray.cancel(ref, force=True)
            raise


def exploration_end(learner) -> int | None:
    """The cycle at which the learner stops exploring: its linear epsilon schedule's end, if that is 0; None for
    a schedule that never ends (constant or exponential, or softmax)."""
    epsilon = learner.epsilon
    if learner.exploration != "epsilon-greedy" or epsilon.shape != "linear" or epsilon.end != 0:
        return None
    return epsilon.cycles


def exploration_warning(learner, cycles: int, window: int, start: int = 0) -> str | None:
    """Why metrics over the last ``window`` of ``cycles`` would measure a driver still exploring, or None.

    The learner's exploration schedule is fixed in cycles (epsilon reaches 0 at
    ``learner.epsilon.cycles``), not scaled to the run; ``start`` is the cycle a
    resumed learner starts from. Only a schedule that ends is checked (a
    constant or exponential one, or softmax, explores throughout by design).
    """
    epsilon, ends = learner.epsilon, exploration_end(learner)
    if not learner.learn or ends is None or epsilon.start == 0:
        return None
    measured = start + cycles - min(window, cycles)
    if measured >= ends:
        return None
    still = "the run ends while still exploring" if start + cycles < ends else \
        f"the measured window starts at cycle {measured:,}"
    return (f"exploration (learner.epsilon, {epsilon.start:g} down to 0) ends at cycle {ends:,}, but {still}: "
            f"the metrics include random exploratory choices; use at least {ends - start + min(window, cycles):,} "
            "cycles for this window, or a shorter window")
