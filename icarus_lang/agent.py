"""Training and evaluating a skill in any world: a program, a world, a reward and a learner in one object.

One cycle of :meth:`Agent.step` is the generic loop every world runs:

    decide      the interpreter evaluates the top plan against the world's sensors
    learn       the learner sees the new calling stack and the reward that followed the last action
    execute     the world carries out the action (None: no action this cycle)
    advance     the world moves on one cycle (by default nothing: time moves in the action functions)
    reward      the reward table weighs the world's reward features in the state reached
    episode     if the world says the episode is over: a terminal update (or, if its time ran out, one more
                bootstrapped update), the traces cut, the world reset

The freeway's ``Drive`` (``freeway/run.py``) is this loop with its behaviour metrics added.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from .check import CheckedProgram, check
from .choice import FirstChooser
from .errors import ConfigError, IcarusError, WorldError
from .interpreter import Decision, Interpreter
from .learning import Divergence, Learner, SharshaSettings
from .learning.saved_state import listed, maybe_number, number, text, whole
from .learning.values import ValueFunction
from .models import Model, file_sha256, load_model, plan_path, save_model
from .parser import parse_file
from .rewards import RewardTable, load_reward, reward_table
from .world import World, keeps_state

EXPLORATION_SEED = 7919  # the learner's random stream is seeded apart from the world's
PROGRESS_EVERY = 500  # cycles between two calls of a progress function


@dataclass
class Step:
    """What one cycle produced, for traces, views and learners."""

    cycle: int  #: cycles run so far, this one included
    decision: Decision  #: the action and the calling stack
    features: dict[str, float]  #: the reward features of the state the action led to
    reward: float | None = None  #: the reward table's value of them (None without a reward)
    episode_over: bool = False  #: this cycle ended an episode (the world has been reset since)


@dataclass
class Summary:
    """What a run of :meth:`Agent.train` or :meth:`Agent.run` did."""

    cycles: int  #: cycles run
    reward_sum: float  #: sum of the rewards over them
    episodes: int  #: episodes completed
    returns: list[float] = field(default_factory=list)  #: each completed episode's sum of rewards

    @property
    def mean_reward(self) -> float:
        """Reward per cycle."""
        return self.reward_sum / self.cycles if self.cycles else 0.0

    @property
    def mean_return(self) -> float | None:
        """Reward per completed episode; None if none was completed."""
        return sum(self.returns) / len(self.returns) if self.returns else None


class Tally:
    """Behaviour in any world, over the cycles recorded: each action's share of them, each reward feature's
    mean, and the reward per cycle and per episode (what a world without metrics of its own reports)."""

    def __init__(self, features: dict[str, str]):
        self.features = features  # name -> description
        self.cycles, self.episodes = 0, 0
        self.sums = dict.fromkeys(features, 0.0)
        self.actions: dict[str, int] = {}
        self.reward_sum, self.rewarded = 0.0, 0
        self.returns: list[float] = []  # of the episodes begun and ended while recording
        self._return: float | None = None  # None until an episode begins while recording

    def record(self, step: Step) -> None:
        self.cycles += 1
        action = step.decision.action
        name = "(none)" if action is None else action.name
        self.actions[name] = self.actions.get(name, 0) + 1
        for feature in self.sums:
            self.sums[feature] += step.features[feature]
        if step.reward is not None:
            self.reward_sum += step.reward
            self.rewarded += 1
            if self._return is not None:
                self._return += step.reward
        if step.episode_over:
            self.episodes += 1
            if self._return is not None:
                self.returns.append(self._return)
            self._return = 0.0

    def state(self) -> dict:
        """What it has recorded, as JSON values (a checkpoint's, ``agent_checkpoint.py``)."""
        return {"cycles": self.cycles, "episodes": self.episodes, "sums": dict(self.sums), "actions": dict(self.actions),
                "reward_sum": self.reward_sum, "rewarded": self.rewarded, "returns": list(self.returns),
                "return": self._return}

    def restore(self, state: dict) -> None:
        """Go on from :meth:`state` (of a tally of the same features); ValueError if it does not fit, before any
        change."""
        sums = {name: number(value) for name, value in state["sums"].items()}
        if sums.keys() != self.sums.keys():
            raise ValueError(f"a tally of the features {sorted(sums)}, not {sorted(self.sums)}")
        actions = {text(name): whole(count) for name, count in state["actions"].items()}
        returns = [number(r) for r in listed(state["returns"])]
        cycles, episodes, rewarded = whole(state["cycles"]), whole(state["episodes"]), whole(state["rewarded"])
        reward_sum, pending = number(state["reward_sum"]), maybe_number(state["return"])
        self.cycles, self.episodes, self.sums, self.actions = cycles, episodes, sums, actions
        self.reward_sum, self.rewarded, self.returns, self._return = reward_sum, rewarded, returns, pending

    def summary(self) -> dict[str, float | int | None]:
        n = max(self.cycles, 1)
        summary: dict[str, float | int | None] = {"cycles": self.cycles, "episodes": self.episodes}
        if self.rewarded:
            summary["reward"] = self.reward_sum / self.rewarded
            summary["return"] = sum(self.returns) / len(self.returns) if self.returns else None
        summary.update({f"action:{name}": count / n for name, count in sorted(self.actions.items())})
        summary.update({f"mean:{name}": total / n for name, total in self.sums.items()})
        return summary

    def definitions(self) -> dict[str, str]:
        """What each entry of :meth:`summary` means."""
        return {"cycles": "cycles recorded", "episodes": "episodes that ended in them",
                "reward": "mean reward per cycle", "return": "mean reward sum of the episodes begun and ended in them",
                **{f"action:{name}": f"fraction of cycles whose action was {name}" for name in self.actions},
                **{f"mean:{name}": f"mean per cycle of: {doc}" if doc else "mean per cycle"
                   for name, doc in self.features.items()}}


class Agent:
    """A program acting in a world; with a reward, learning its choices with SHARSHA.

    ``program``: a checked program, or the path of a ``.icarus`` file checked against the world's
    vocabulary (``top`` names its top plan). ``reward``: a :class:`RewardTable`, a dict of weights
    over the world's reward features, or the path of a TOML table; without one nothing is learned
    and the first applicable option is taken. ``learner``: SHARSHA's settings (the defaults without),
    or a :class:`Learner` built elsewhere. ``seed`` fixes the learner's exploration; the world's own
    randomness is the world's. ``functions`` and ``cycle`` continue trained values (see :meth:`load`).
    """

    def __init__(self, program: CheckedProgram | str | Path, world: World, *,
                 reward: RewardTable | Mapping[str, float] | str | Path | None = None,
                 learner: SharshaSettings | Learner | None = None, seed: int = 0, top: str | None = None,
                 chooser=None, functions: dict[str, ValueFunction] | None = None, cycle: int = 0):
        if not isinstance(world, World):
            raise TypeError(f"an Agent needs a World, not {type(world).__name__}")
        self.plan_file, self.plan_sha256, self.program = _program(program, world, top)
        self.world, self.seed = world, seed
        if reward is None or isinstance(reward, (RewardTable, Mapping)):
            self.reward_table = None if reward is None else reward_table(reward, world.reward_features)
        else:
            self.reward_table = load_reward(reward, world.reward_features)
        try:
            self.features = world.feature_values()
        except IcarusError:
            raise
        except Exception as error:  # the world's own code, read before the first cycle as at every other
            raise _world_failed(error, 0, "before the first cycle") from error
        if isinstance(learner, Learner):
            self.learner: Learner | None = learner
        elif self.reward_table is not None:
            self.learner = self._learner(learner or SharshaSettings(), functions, cycle)
        else:
            self.learner = None
        self.interpreter = Interpreter(self.program, world, self.learner or chooser or FirstChooser())
        self.diagnostics = None
        self.cycle = 0  # cycles run by this agent
        self.reward: float | None = None  # what the learner gets with the next stack: None after an episode end
        self.reward_sum = 0.0
        self.episodes, self.episode_return, self.returns = 0, 0.0, []

    def _learner(self, settings: SharshaSettings, functions, cycle: int) -> Learner:
        state = {}
        if settings.state_features:  # the reward's conditions, as this agent last measured them
            names = tuple(name for name in self.reward_table.weights if name in self.world.conditions)
            state = {"state": names, "read_state": lambda: [self.features[name] for name in names]}
        settings = applied_settings(settings, self.world)
        return Learner(settings, seed=self.seed + EXPLORATION_SEED, functions=functions if functions is not None else {},
                       cycle=cycle, continuing=is_continuing(self.world), **state)

    # -- the loop -------------------------------------------------------------------------

    def step(self) -> Step:
        """One cycle of the loop in the module's docstring."""
        decision = self.interpreter.decide()
        learner = self.learner
        if learner is not None:
            learner.observe(decision.stack, self.reward)
        world = self.world
        try:
            world.execute(decision.action)
            world.advance()
            features = self.features = world.feature_values()
        except IcarusError:
            raise
        except Exception as error:  # the world's own code
            raise _world_failed(error, self.cycle + 1) from error
        reward = None
        if self.reward_table is not None:
            reward = self.reward_table.reward(features)
            self.reward_sum += reward
            self.episode_return += reward
        self.reward = reward
        self.cycle += 1
        if self.diagnostics is not None:
            self.diagnostics.end_cycle(reward)
        try:
            over = world.episode_over()
            if over:
                self._end_episode(reward)
        except IcarusError:
            raise
        except Exception as error:
            raise _world_failed(error, self.cycle) from error
        return Step(self.cycle, decision, features, reward, over)

    def _end_episode(self, reward: float | None) -> None:
        learner = self.learner
        if learner is not None and learner.settings.learn and self.world.time_ran_out():
            # Not a terminal state: the learner bootstraps from what the skill would do next there, as in any
            # cycle, and only then are the traces cut, with no terminal update (docs/worlds.md, "Episodes").
            learner.observe(self.interpreter.decide().stack, reward, cycle=False)
            reward = None
        self.episodes += 1
        self.returns.append(self.episode_return)
        self.episode_return = 0.0
        if self.learner is not None:
            self.learner.end_episode(reward)
        self.reward = None  # nothing carries over into the next episode
        self.world.reset()
        self.interpreter.cycle_state.forget_sequences()
        self.features = self.world.feature_values()

    def train(self, cycles: int, progress: Callable[[int, int], None] | None = None) -> Summary:
        """Run ``cycles`` cycles, learning if this agent learns; ``progress(done, cycles)`` is called
        every 500 cycles and at the end."""
        reward_sum, episodes = self.reward_sum, self.episodes
        for done in range(1, cycles + 1):
            self.step()
            if progress is not None and (done % PROGRESS_EVERY == 0 or done == cycles):
                progress(done, cycles)
        return Summary(cycles, self.reward_sum - reward_sum, self.episodes - episodes, self.returns[episodes:])

    def run(self, cycles: int, progress: Callable[[int, int], None] | None = None) -> Summary:
        """The same loop as :meth:`train`, named for evaluating a :meth:`greedy` copy."""
        return self.train(cycles, progress)

    # -- checkpoints ----------------------------------------------------------------------

    def state(self) -> dict:
        """Everything this agent's future depends on between two cycles, as JSON values: the interpreter's,
        the learner's, the diagnostics' and the world's own (``World.state()``, which a world may define:
        docs/worlds.md, "Checkpoints"). A new agent of the same program, world, reward, settings and seed,
        given it by :meth:`restore`, goes on as this one would, bit for bit."""
        if not keeps_state(self.world):
            raise ValueError(f"{type(self.world).__name__} defines no state() and restore(): its state cannot be kept")
        return {"cycle": self.cycle, "reward": self.reward, "reward_sum": self.reward_sum, "episodes": self.episodes,
                "episode_return": self.episode_return, "returns": list(self.returns),
                "features": dict(self.features), "world": self.world.state(), "interpreter": self.interpreter.state(),
                "learner": None if self.learner is None else self.learner.state(),
                "diagnostics": None if self.diagnostics is None else self.diagnostics.state()}

    def restore(self, state: dict, diagnostics: bool = True) -> None:
        """Go on from :meth:`state`; ``diagnostics``: the recorded diagnostics' too (those being recorded
        already, with the settings and window of the saved ones). ValueError (KeyError, TypeError) if it does
        not fit."""
        if (state["learner"] is None) != (self.learner is None):
            raise ValueError("a checkpoint of an agent that " + ("learns" if self.learner is None else "learns nothing"))
        features = {name: number(value) for name, value in state["features"].items()}
        if features.keys() != self.features.keys():
            raise ValueError(f"the features {sorted(features)}, not the world's {sorted(self.features)}")
        numbers = (whole(state["cycle"]), maybe_number(state["reward"]), number(state["reward_sum"]),
                   whole(state["episodes"]), number(state["episode_return"]), [number(r) for r in listed(state["returns"])])
        if self.learner is not None:
            self.learner.restore(state["learner"])
        if diagnostics and self.diagnostics is not None:  # checked against the learner's functions: after it
            self.diagnostics.restore(state["diagnostics"])
        self.interpreter.restore(state["interpreter"])
        self.world.restore(state["world"])
        self.cycle, self.reward, self.reward_sum, self.episodes, self.episode_return, self.returns = numbers
        self.features = features

    def record_diagnostics(self, settings=None, window_from: int = 0):
        """From now on record what the learner met and chose, and its learning curve
        (``learning/diagnostics.py``); :meth:`report` gives them. ``window_from``: the cycle of this
        run where the final window starts."""
        from .learning.diagnostics import Diagnostics

        if self.learner is None:
            raise ValueError("an agent without a reward learns nothing: there are no diagnostics to record")
        interpreter = self.interpreter
        self.diagnostics = Diagnostics(self.learner, interpreter.choice_points.values(), window_from, settings)
        interpreter.chooser = self.diagnostics  # it passes every choice on to the learner
        return self.diagnostics

    def report(self):
        """The diagnostics recorded so far (a ``learning.diagnostics.Report``), or None."""
        return self.diagnostics.report() if self.diagnostics is not None else None

    # -- evaluation and models --------------------------------------------------------------

    def trained_functions(self) -> dict[str, ValueFunction]:
        """A copy of the learned values, traces folded in; Divergence if one is not finite.

        Folding changes the learner's arithmetic from then on (rescaled traces), so the learner is
        put back as it was: an agent copied or saved along the way trains the same values as one never.
        """
        learner = self.learner
        if learner is None:
            return {}
        before = learner.state()
        try:
            if not learner.finite():
                raise Divergence(f"cycle {learner.cycle}: a value estimate is not a finite number")
            return {key: ValueFunction.from_json(key, vf.to_json()) for key, vf in learner.functions.items()}
        finally:
            learner.restore(before)

    def greedy(self, world: World | None = None) -> Agent:
        """A frozen copy for evaluation: the option of highest learned value at every choice point, nothing
        learned. It acts in ``world`` (default: this agent's own, which it moves on). A fresh agent's copy
        is the untrained skill: every value is 0, so it takes the first applicable option. The copy is of
        this agent's class (a GymAgent's is a GymAgent, so ``world`` must suit that class too), whose
        constructor takes the Agent's arguments."""
        world = world if world is not None else self.world
        kind = type(self)
        if self.learner is None:
            return kind(self.program, world, reward=self.reward_table, seed=self.seed)
        copy = kind(self.program, world, reward=self.reward_table, seed=self.seed,
                     learner=self.learner.settings.frozen(), functions=self.trained_functions(),
                     cycle=self.learner.cycle)
        copy.plan_file, copy.plan_sha256 = self.plan_file, self.plan_sha256
        return copy

    def model(self, world: dict | None = None, metrics: dict | None = None) -> Model:
        """What :meth:`save` writes: the values, settings, reward and plan; ``world`` describes the world
        (default: its class), ``metrics`` what the training measured (default: its rewards)."""
        if self.learner is None or self.reward_table is None:
            raise ValueError("an agent without a reward has learned nothing to save")
        if metrics is None:
            summary = Summary(self.cycle, self.reward_sum, self.episodes, self.returns)
            metrics = {"cycles": self.cycle, "mean_reward": summary.mean_reward, "episodes": self.episodes,
                       "mean_return": summary.mean_return}
        kind = type(self.world)
        return Model(self.plan_file, self.plan_sha256, self.learner.settings, self.trained_functions(),
                     self.reward_table.to_json(), world or {"class": f"{kind.__module__}.{kind.__qualname__}"},
                     self.seed, self.learner.cycle, metrics)

    def save(self, path: str | Path) -> None:
        """Write the model as JSON, atomically (``models.py``)."""
        save_model(self.model(), path)

    @classmethod
    def load(cls, path: str | Path, world: World, program: CheckedProgram | str | Path | None = None,
             top: str | None = None) -> Agent:
        """An agent continuing a saved model in ``world``; its plan file is read again (or ``program``
        given) and must be the one it was trained on. ``.greedy()`` of it evaluates the model."""
        model = load_model(path)
        if program is None:
            program = plan_path(model, path)
        agent = cls(program, world, reward=_saved_reward(model, world, str(path)), learner=model.learner,
                    seed=model.seed, top=top, functions=model.functions, cycle=model.cycles)
        if agent.plan_sha256 != model.plan_sha256:
            raise ConfigError(str(path), "plan.sha256",
                              f"the model was trained on a different plan ({model.plan_file}, sha256 "
                              f"{model.plan_sha256[:12]}...) than {agent.plan_file} (sha256 {agent.plan_sha256[:12]}...); "
                              "its values belong to that plan")
        return agent


def _world_failed(error: Exception, cycle: int, when: str = "") -> WorldError:
    from .world_loader import user_failure

    return WorldError(f"the world failed {when or f'in cycle {cycle:,}'}: {user_failure(error)}")


def is_continuing(world: World) -> bool:
    """Whether ``world`` runs on without episodes: one that defines episode_over (its class, or assigned to the
    world) can end an episode."""
    return getattr(world.episode_over, "__func__", None) is World.episode_over


def applied_settings(settings: SharshaSettings, world: World) -> SharshaSettings:
    """The learner settings an agent in ``world`` learns by, as its model records them: rewards are not centred
    where episodes end."""
    return settings if is_continuing(world) else replace(settings, reward_centering=0.0)


def _program(program, world: World, top: str | None) -> tuple[str, str, CheckedProgram]:
    """The plan's file, its SHA-256 (what a model is checked against) and the checked program."""
    if isinstance(program, CheckedProgram):
        file, source = program.program.file, program.program.source
        if Path(file).is_file():
            return file, file_sha256(file), program
        return file, hashlib.sha256(source.encode("utf-8")).hexdigest(), program
    path = Path(program)
    checked = check(parse_file(path), world.vocabulary, top)
    return str(path), file_sha256(path), checked


def _saved_reward(model: Model, world: World, file: str) -> RewardTable:
    saved = model.reward
    if not isinstance(saved.get("weights"), dict):
        raise ConfigError(file, "reward.weights", "malformed model: expected a table of reward weights")
    try:
        return reward_table(saved["weights"], world.reward_features, str(saved.get("name", "reward")),
                            str(saved.get("description", "")), file, "reward.weights")
    except ConfigError as error:  # most often a model of another world: say which
        trained = model.world if isinstance(model.world, dict) else {}
        where = next((f"{label} {trained[key]}" for key, label in (("env", "the env"), ("factory", "the world"),
                                                                     ("class", "a world of class"))
                      if isinstance(trained.get(key), str)), "the freeway" if "freeway" in trained else "")
        raise ConfigError(error.file, error.key, f"{error.expected} (it was trained in {where})" if where
                          else error.expected) from None
