"""The skill against flat deep RL: one training run of SHARSHA, or of Stable-Baselines3's DQN or PPO.

All three drive the same freeway (the settings an experiment's runs use),
from the same seed (so the same traffic), for the same number of cycles,
under the same reward table; each run is measured as an experiment's
trained run is (``runner.run_job``): the behaviour metrics and the reward
per cycle over the last ``window`` cycles. Besides, a run records its
reward per block of ``block`` cycles (the learning curve) and its
collisions over the whole run, while it learns.

SHARSHA runs the skill ``plans/drive.icarus`` through
:class:`~icarus_lang.freeway.train.Training`, as ``icarus experiment``
does. The flat agents learn on ``icarus/Freeway-v0`` (one episode as long
as the run, so it never restarts where SHARSHA's drive goes on) and see
its Box observation: every sensor the skill's plans can call, each value
that may be missing beside a 0/1 flag (docs/gymnasium.md). DQN and PPO
need the ``[baselines]`` extra (Stable-Baselines3 and CPU torch).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..config import as_json

LEARNERS = ("sharsha", "dqn", "ppo")
FLAT = ("dqn", "ppo")
HYPERPARAMETERS = ("default", "tuned")
EXTRA_MISSING = ("DQN and PPO need the [baselines] extra (Stable-Baselines3 and CPU torch): "
                 "pip install '.[baselines]'")

# One stated tuned set per flat learner, not searched here: the RL Baselines3 Zoo's sets for CartPole-v1
# (a small discrete-action control task; one env instead of its 8 for PPO, so n_steps*8; constant rates where
# the zoo anneals them linearly), and the
# observation normalised, as the freeway's sensors range from 0/1 flags to 500 ft.
TUNED = {
    "dqn": {"learning_rate": 2.3e-3, "batch_size": 64, "buffer_size": 100_000, "learning_starts": 1_000,
            "gamma": 0.99, "target_update_interval": 10, "train_freq": 256, "gradient_steps": 128,
            "exploration_fraction": 0.16, "exploration_final_eps": 0.04, "policy_kwargs": {"net_arch": [256, 256]}},
    "ppo": {"n_steps": 256, "batch_size": 256, "gae_lambda": 0.8, "gamma": 0.98, "n_epochs": 20,
            "ent_coef": 0.0, "learning_rate": 1e-3, "clip_range": 0.2},
}
NORMALISED = {"default": False, "tuned": True}  # the tuned set also normalises the observation (VecNormalize)


class ExtraMissing(RuntimeError):
    """Stable-Baselines3 or torch is not installed."""


@dataclass(frozen=True)
class BaselineJob:
    """One run: a learner trained under a reward table at a density, from a seed."""

    learner: str  #: sharsha, dqn or ppo
    driver: str  #: the reward table's file stem in ``rewards``
    density: str  #: low, high or cars per mile per lane
    seed: int  #: fixes the traffic, the learner's initial weights and its exploration
    cycles: int  #: the run's length
    window: int  #: the metrics and the final reward over the last this many cycles
    hyperparameters: str = "default"  #: a flat learner's: SB3's defaults or the tuned set (TUNED)
    plan: str = "plans/drive.icarus"  #: SHARSHA's skill
    rewards: str = "rewards"  #: folder of reward tables
    block: int = 1_000  #: cycles per point of the learning curve
    config: str = ""  #: SHARSHA's [learner] settings, a TOML file ("": the defaults)

    @property
    def name(self) -> str:
        """The file stem of the run's result."""
        if self.learner != "sharsha":
            tag = f"{self.learner}-{self.hyperparameters}"
        else:  # another skill's runs are other runs
            tag = "sharsha" if self.plan == "plans/drive.icarus" else f"sharsha-{Path(self.plan).stem}"
            tag += f"-{Path(self.config).stem}" if self.config else ""
        return f"{tag}/{self.density}/{self.driver}/seed{self.seed}"

    def learner_settings(self, base: Path) -> dict | None:
        """SHARSHA's settings as JSON (a saved run is reused only while they are the same); None for DQN and PPO."""
        return as_json(sharsha_settings(self, base)) if self.learner == "sharsha" else None


@dataclass
class Recording:
    """What a run measures as it goes, cycle by cycle."""

    cycles: int  #: the run's length
    window: int  #: metrics over the last this many cycles
    block: int  #: cycles per point of the learning curve
    metrics: object = None  #: the behaviour metrics of the window (freeway.features.Metrics)
    curve: list[float] = field(default_factory=list)  #: reward per cycle of each block
    collisions: int = 0  #: cycles with a collision, over the whole run
    reward_sum: float = 0.0  #: over the whole run
    window_reward_sum: float = 0.0  #: over the window
    cycle: int = 0  #: cycles recorded
    _block_sum: float = 0.0

    def __post_init__(self):
        from ..freeway.features import Metrics

        self.metrics = Metrics()

    def record(self, world, features: dict[str, float], reward: float) -> None:
        """One cycle: ``world`` after it moved, ``features`` its reward features, ``reward`` the table's reward."""
        self.collisions += features["collision"] > 0
        self.reward_sum += reward
        self._block_sum += reward
        if self.cycle >= self.cycles - self.window:
            self.window_reward_sum += reward
            self.metrics.record(world.last_action, features, world.agent_lane, world.following_gap())
        self.cycle += 1
        if self.cycle % self.block == 0 or self.cycle == self.cycles:
            self.curve.append(self._block_sum / (self.cycle - self.block * len(self.curve)))
            self._block_sum = 0.0


def _settings(density: str):
    """The freeway an experiment's runs drive at ``density`` (the code's settings, no config file)."""
    from ..freeway.run import parse_density
    from ..settings import load_settings

    return load_settings(None).freeway_at(parse_density(density))


def run(job: BaselineJob, root: str | Path = ".", progress: Callable[[int], None] | None = None) -> dict:
    """Train ``job``; its result as a dict (see :func:`result`). ``progress(cycle)`` is told every ``job.block``
    cycles. ExtraMissing for a flat learner without Stable-Baselines3."""
    if job.learner not in LEARNERS:
        raise ValueError(f"learner must be one of {', '.join(LEARNERS)}, not {job.learner!r}")
    if job.hyperparameters not in HYPERPARAMETERS:
        raise ValueError(f"hyperparameters must be one of {', '.join(HYPERPARAMETERS)}, not {job.hyperparameters!r}")
    from ..freeway.features import FEATURES
    from ..rewards import load_reward

    base = Path(root)
    reward = load_reward(base / job.rewards / f"{job.driver}.toml", FEATURES)
    recording = Recording(job.cycles, min(job.window, job.cycles), job.block)
    started = time.perf_counter()
    if job.learner == "sharsha":
        learner = sharsha_settings(job, base)
        _run_sharsha(job, base, reward, recording, progress, learner)
        settings = as_json(learner)
    else:
        _run_flat(job, reward, recording, progress)
        settings = None
    return {**result(job, recording, time.perf_counter() - started), "learner_settings": settings}


def sharsha_settings(job: BaselineJob, base: Path):
    from ..settings import load_settings

    return load_settings(base / job.config if job.config else None, ("learner",)).learner


def _run_sharsha(job, base: Path, reward, recording: Recording, progress, learner) -> None:
    from ..freeway.train import Training

    drive = Training(base / job.plan, reward=reward, freeway=_settings(job.density), learner=learner,
                     seed=job.seed, cycles=job.cycles, window=recording.window, diagnostics=None).drive
    for cycle in range(1, job.cycles + 1):
        features = drive.step().features
        recording.record(drive.world, features, drive.reward)
        if progress is not None and cycle % job.block == 0:
            progress(cycle)


def flat_modules():
    try:
        import stable_baselines3
        import torch
    except ImportError as error:
        raise ExtraMissing(f"{EXTRA_MISSING} ({error})") from None
    return stable_baselines3, torch


def _run_flat(job, reward, recording: Recording, progress) -> None:
    import gymnasium

    from ..envs.freeway_env import FreewayEnv

    sb3, torch = flat_modules()
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)  # a small MLP: more threads only contend with the other runs on the machine

    class Recorder(gymnasium.Wrapper):
        """Records each cycle the agent drives, as the skill's runs are recorded."""

        def step(self, action):
            observation, gained, terminated, truncated, info = self.env.step(action)
            recording.record(self.env.unwrapped.world, info["features"], gained)
            if progress is not None and recording.cycle % job.block == 0:
                progress(recording.cycle)
            return observation, gained, terminated, truncated, info

    class StopAtBudget(BaseCallback):
        """PPO collects whole rollouts: stop at exactly the budget, as SHARSHA's run does."""

        def _on_step(self) -> bool:
            return recording.cycle < job.cycles

    # One episode as long as the run: the freeway never terminates, and SHARSHA's drive never restarts.
    env = DummyVecEnv([lambda: Recorder(FreewayEnv(reward=reward, settings=_settings(job.density),
                                                   max_cycles=job.cycles))])
    if NORMALISED[job.hyperparameters]:
        env = VecNormalize(env, norm_obs=True, norm_reward=False)
    kwargs = TUNED[job.learner] if job.hyperparameters == "tuned" else {}
    algorithm = {"dqn": sb3.DQN, "ppo": sb3.PPO}[job.learner]
    # SB3 seeds the env's first reset with ``seed``: the traffic of FreewayWorld(settings, seed), SHARSHA's.
    model = algorithm("MlpPolicy", env, seed=job.seed, device="cpu", verbose=0, **kwargs)
    # SB3's own logger makes an empty /tmp/SB3-<date> folder every run; the recording is this run's log.
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(total_timesteps=job.cycles, callback=StopAtBudget())
    if recording.cycle != job.cycles:
        raise RuntimeError(f"{job.name}: drove {recording.cycle} cycles, not {job.cycles}")


def cycles_to_90(curve: list[float], final: float, block: int) -> int:
    """Cycles until the learning curve first closes 90% of the way from its first block's reward to ``final``.

    Rewards here are mostly penalties (negative), so "90% of the final reward" is taken as 90% of the
    improvement; a run that never improves on its first block has reached it there.
    """
    if not curve:
        return 0
    target = curve[0] + 0.9 * (final - curve[0])
    for i, value in enumerate(curve):
        if value >= target:
            return (i + 1) * block
    return len(curve) * block


def result(job: BaselineJob, recording: Recording, seconds: float) -> dict:
    """A run's result in the shape of an experiment's (``job``, ``metrics``, ``window_reward``, ``seconds``:
    what ``summary.runs_csv`` reads), with the learning curve and the baseline's own measures."""
    window = recording.window
    final = recording.window_reward_sum / max(window, 1)
    metrics = recording.metrics.summary()
    return {
        "job": {"study": "paper", "learner": job.learner, "hyperparameters": job.hyperparameters,
                "density": job.density, "driver": job.driver, "seed": job.seed, "cycles": job.cycles,
                "window": window, "plan": job.plan if job.learner == "sharsha" else "",
                "reward": f"{job.rewards}/{job.driver}.toml", "config": job.config},
        "metrics": metrics,
        "window_reward": final,
        "reward_mean": recording.reward_sum / max(recording.cycle, 1),
        "collisions_training": recording.collisions,
        "collisions_window": metrics["collisions"],
        "cycles_to_90": cycles_to_90(recording.curve, final, job.block),
        "block": job.block,
        "curve": recording.curve,
        "seconds": seconds,
        "seconds_per_1000": 1000 * seconds / max(recording.cycle, 1),
    }
