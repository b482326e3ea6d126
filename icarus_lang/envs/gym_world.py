"""A Gymnasium environment as an Icarus world, through a binding file (``binding.py``).

Each cycle the plan's action becomes the env's discrete action:
:meth:`GymWorld.execute` records it, :meth:`GymWorld.advance` steps the env
with it, and the sensors read the observation the step returned. The
reward features are ``reward``, the env's own, and the binding's named
ones. When the env says the episode is over (terminated or truncated),
:meth:`GymWorld.episode_over` is true, and :meth:`GymWorld.reset` starts
the next episode, seeded from the env's own generator.

A seeded GymWorld keeps its state for exact resume (docs/worlds.md,
"Checkpoints") without the env's: an env's internals are not JSON, but
everything about an episode follows from the env's generator at its reset
and the actions since. :meth:`GymWorld.state` keeps those (the generator's
state as numpy gives it, plain numbers); :meth:`GymWorld.restore` resets a
fresh env from that generator state and steps it through the actions again,
and refuses if the env does not come back to the observation it had.
"""

from __future__ import annotations

import hashlib
import math
import re
from pathlib import Path

import gymnasium

from ..errors import ConfigError
from ..learning.saved_state import listed, number, truth, whole
from ..world import World
from .binding import ENV_REWARD, Binding, load_binding

EVENTS = ("reward", "terminated", "truncated")  # names a feature may read that belong to the step, not the state


class GymWorld(World):
    """``env`` (a Gymnasium id or an Env with a Discrete action space) under ``binding`` (a file or a Binding).

    ``seed`` seeds the first episode's reset; later resets continue the env's
    generator, so one seed fixes every episode. ``env_options`` go to
    ``gymnasium.make`` when ``env`` is an id.
    """

    def __init__(self, env: str | gymnasium.Env, binding: str | Path | Binding, seed: int | None = None,
                 **env_options):
        super().__init__()
        self.binding = binding if isinstance(binding, Binding) else load_binding(binding)
        self.env = gymnasium.make(env, **env_options) if isinstance(env, str) else env
        self.binding.check_spaces(self.env.observation_space, self.env.action_space)
        self.scope: dict[str, object] = {"obs": None, "reward": 0.0, "terminated": False, "truncated": False}
        for quantity in self.binding.sensors:
            self.add_sensor(quantity.name, self._sensor(quantity), arity=0,
                            returns="boolean" if quantity.expression.boolean else "number", doc=quantity.doc)
        for name, value in self.binding.actions.items():
            self.add_action(name, lambda value=value: self._take(value), arity=0, doc=f"the env's action {value}")
        self.step_reward = 0.0  # the env's reward for the last step
        docs = self.binding.feature_docs
        self.add_feature(ENV_REWARD, lambda: self.step_reward, docs[ENV_REWARD])
        for quantity in self.binding.features:
            self.add_feature(quantity.name, self._feature(quantity.name, quantity.expression.evaluate), quantity.doc,
                             condition=not quantity.expression.names & set(EVENTS))
        self.default_reward = self.binding.default_reward  # what to train by when no reward table is given
        self.pending: int | None = None  # the env action of this cycle, once the plan has chosen one
        self.episode = 0  # episodes finished
        self.episode_return = 0.0  # the env's rewards summed over the episode under way
        self.returns: list[float] = []  # each finished episode's return
        self.terminated = self.truncated = False
        self.seed = seed
        self._began: dict | None = None  # the env generator's state before this episode's reset (None: the first)
        self._actions: list[int] = []  # the env actions stepped since that reset
        self._observe(self.env.reset(seed=seed)[0])

    def _observe(self, obs) -> None:
        # Python numbers, not numpy's: sensors must return int, float or bool, and Python's are faster here.
        self.scope["obs"] = obs.ravel().tolist() if hasattr(obs, "ravel") else obs

    def _take(self, value: int) -> None:
        self.pending = value

    def execute(self, action) -> None:
        """Record the cycle's action; None (the plan returned none) takes the binding's default-action."""
        self.pending = None
        if action is None:
            if self.binding.default_action is None:
                raise ConfigError(self.binding.file, "default-action",
                                  "the plan returned no action this cycle: name the action to take then")
            self.pending = self.binding.actions[self.binding.default_action]
        else:
            super().execute(action)

    def advance(self) -> None:
        """Step the env with the cycle's action."""
        obs, reward, terminated, truncated, _ = self.env.step(self.pending)
        self._actions.append(self.pending)
        self._observe(obs)
        reward = float(reward)
        if not math.isfinite(reward):  # it would make every sum and mean of the run infinite or NaN
            raise ValueError(f"the env's reward for the step was {reward}: an env's rewards must be finite numbers")
        self.terminated, self.truncated = bool(terminated), bool(truncated)
        scope = self.scope
        scope["reward"], scope["terminated"], scope["truncated"] = reward, self.terminated, self.truncated
        self.step_reward = reward
        self.episode_return += reward

    def _sensor(self, quantity):
        evaluate, scope = quantity.expression.evaluate, self.scope
        where = f"{self.binding.file}: sensors.{quantity.name} = {quantity.expression.text!r}"

        def read():
            try:
                return evaluate(scope)
            except Exception as error:  # reported by the plan's call of the sensor: say where the sensor is written
                try:
                    located = type(error)(f"{error} ({where})")
                except Exception:  # an exception type that takes other arguments: as it was
                    raise error from None
                raise located from error
        return read

    def _feature(self, name: str, evaluate):
        def value() -> float:
            try:
                return float(evaluate(self.scope))
            except (ArithmeticError, ValueError, TypeError) as error:
                raise ConfigError(self.binding.file, f"features.{name}", f"cannot be computed: {error}") from None
        return value

    def episode_over(self) -> bool:
        return self.terminated or self.truncated

    def time_ran_out(self) -> bool:
        return self.truncated and not self.terminated

    def reset(self) -> None:
        """The next episode (its seed drawn by the env's generator)."""
        self.returns.append(self.episode_return)
        self.episode += 1
        self.episode_return = 0.0
        self.terminated = self.truncated = False
        self.step_reward = 0.0
        self.scope.update(reward=0.0, terminated=False, truncated=False)
        self._began, self._actions = self._generator_state(), []
        self._observe(self.env.reset()[0])

    def _generator_state(self) -> dict:
        return _plain(self.env.unwrapped.np_random.bit_generator.state)

    def state(self) -> dict:
        """Everything the world's future depends on, as JSON values: the env's generator before the episode's
        reset, the actions since, and the episode counts. ValueError for a world built without a seed, whose
        first episode no state can replay."""
        if self.seed is None:
            raise ValueError("a GymWorld built without a seed keeps no state: its first episode cannot be replayed")
        return {"seed": self.seed, "began": self._began, "actions": list(self._actions), "obs": _digest(self.scope["obs"]),
                "episode": self.episode, "episode_return": self.episode_return, "returns": list(self.returns),
                "step_reward": self.step_reward, "terminated": self.terminated, "truncated": self.truncated}

    def restore(self, state: dict) -> None:
        """Put this freshly built world (of the same env, binding and seed) into ``state``: the episode's reset
        from the generator state it began with, then its actions again. ValueError if the env then observes
        otherwise than it did (an env whose future its generator does not fix)."""
        if not isinstance(state, dict):
            raise ValueError(f"expected a table, found {type(state).__name__}")
        missing = [key for key in STATE_KEYS if key not in state]
        if missing:
            raise ValueError(f"missing {', '.join(missing)}")
        if state["seed"] != self.seed:
            raise ValueError(f"a state of the env seeded {state['seed']!r}, not {self.seed!r}"[:200])
        known = set(self.binding.actions.values())
        actions = listed(state["actions"])
        if not all(type(a) is int and a in known for a in actions):
            raise ValueError(f"actions: expected the binding's env actions {sorted(known)}")
        if not (isinstance(state["obs"], str) and re.fullmatch("[0-9a-f]{32}", state["obs"])):
            raise ValueError("obs: expected the observation's digest, 32 hexadecimal digits")
        began = state["began"]
        if began is not None:
            if not isinstance(began, dict):
                raise ValueError(f"began: expected a generator's state, found {type(began).__name__}")
            try:
                self.env.unwrapped.np_random.bit_generator.state = began
            except (TypeError, ValueError, KeyError, OverflowError) as error:
                raise ValueError(f"began: not a state numpy's generator takes ({error})"[:300]) from None
            self._observe(self.env.reset()[0])
        name = self.env.spec.id if self.env.spec else type(self.env).__name__
        for number_of, action in enumerate(actions, 1):
            obs, _, terminated, truncated, _ = self.env.step(action)
            if terminated or truncated:  # the world resets in the step an episode ends: its run's never ended here
                raise NotReproducible(f"{name}'s episode ended at action {number_of:,} of the {len(actions):,} "
                                      "replayed, which the run's had not: its episodes are not fixed by its generator "
                                      "and actions, so it cannot be resumed exactly")
            self._observe(obs)
        if _digest(self.scope["obs"]) != state["obs"]:
            raise NotReproducible(f"{name} did not come back to the observation it had: its episodes are not fixed by "
                                  "its generator and actions, so it cannot be resumed exactly")
        self._began, self._actions = began, actions
        self.episode, self.episode_return = whole(state["episode"]), number(state["episode_return"])
        self.returns = [number(r) for r in listed(state["returns"])]
        self.step_reward = number(state["step_reward"])
        self.terminated, self.truncated = truth(state["terminated"]), truth(state["truncated"])
        self.scope.update(reward=self.step_reward, terminated=self.terminated, truncated=self.truncated)


STATE_KEYS = ("seed", "began", "actions", "obs", "episode", "episode_return", "returns", "step_reward", "terminated",
              "truncated")


class NotReproducible(ValueError):
    """A world's state that its env does not come back to: a checkpoint of a run that cannot go on exactly."""


def _digest(obs) -> str:
    # repr keeps every float exactly, inf and nan too, which JSON could not; a digest keeps a large observation small.
    return hashlib.sha256(repr(obs).encode()).hexdigest()[:32]


def _plain(value):
    """numpy's generator state as JSON gives it back: dicts of str keys, lists, ints, strings."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):  # a numpy array or scalar (MT19937 keeps its key as an array)
        return _plain(value.tolist())
    return value
