"""What of a trained model fits the plan file it is used with, said once for ``train --resume``, ``show
--model`` and ``run --model``."""

from __future__ import annotations

import contextlib
from pathlib import Path

from rich.markup import escape

from icarus_lang.errors import IcarusCheckError

from .app import abort, errors, warn

SHOWN = 4  # vanished value functions named in the note; the rest are counted


def fit_model(model, program, plan_file: str | Path, model_file: str | Path) -> None:
    """Keep the model's value functions that fit ``program`` (the checked ``plan_file``); when the file changed
    since training or some vanished, say on stderr what carried over; abort if none of them fits."""
    from icarus_lang.learning.paths import carry_over
    from icarus_lang.models import file_sha256

    warn_if_empty(model.functions, model_file)
    carried = carry_over(model.functions, program)
    actual = file_sha256(plan_file)
    if actual == model.plan_sha256 and not carried.vanished:
        return
    total = len(model.functions)
    if total and not carried.kept:
        abort(f"{model_file}: none of its {total:,} value functions fits {plan_file} (trained on {model.plan_file}, "
              f"sha256 {model.plan_sha256[:12]}...): no calling path of its plans is left")
    model.functions = carried.kept
    changed = (f"{plan_file} changed since the model was trained (sha256 {model.plan_sha256[:12]}... then, "
               f"{actual[:12]}... now): " if actual != model.plan_sha256 else "")
    lines = [f"{changed}{len(carried.kept):,} of {total:,} value functions carry over; calling paths new to the "
             "file start at zero"]
    if carried.vanished:
        lines.append(f"{len(carried.vanished):,} vanished:")
        lines += [f"  {key} ({why})" for key, why in carried.vanished[:SHOWN]]
        if len(carried.vanished) > SHOWN:
            lines.append(f"  ... and {len(carried.vanished) - SHOWN:,} more")
    errors.print("[cyan]note:[/] " + escape("\n".join(lines)), highlight=False, soft_wrap=True)


def fit_resumed(resumed, resume_file: str, plan_file: Path, world, here: tuple[str | None, str | None]) -> dict:
    """The value functions of a model resumed in a world of yours (``world``; ``here``: its --world factory, its
    --env) that fit the plan there, as :func:`fit_model` keeps them; a warning first if it was trained elsewhere."""
    import icarus_lang
    from icarus_lang.world_loader import world_key

    trained = trained_in(resume_file, resumed)
    if (trained[1], trained[0] and world_key(trained[0])) != (here[1], here[0] and world_key(here[0])):
        warn(f"{resume_file} was trained in {_named(trained[0], trained[1])}; its values that fit {plan_file} train "
             f"on in {_named(*here)}")
    fit_model(resumed, icarus_lang.load(plan_file, world.vocabulary), plan_file, resume_file)
    return resumed.functions


def warn_if_empty(functions: dict, model_file: str | Path) -> None:
    """Say on stderr that a model without value functions chooses as the untrained skill does."""
    if not functions:
        warn(f"{model_file} holds no value functions: every option is valued 0 (driven, it takes the first "
             "applicable option everywhere; trained on, it learns from zero)")


def warn_rebinned(functions: dict, learner, model_file: str | Path) -> None:
    """Say on stderr how many of a resumed model's value functions start again at zero because the learner
    bins their features otherwise (``feature_bins``) than they were trained with; a bias alone keeps its value."""
    from icarus_lang.learning.values import binnable

    rebinned = [vf for vf in functions.values() if vf.bins != learner.feature_bins and binnable(vf)]
    if rebinned:
        warn(f"{model_file}: {len(rebinned):,} value functions were trained with feature_bins = "
             f"{list(rebinned[0].bins)}, the learner now has {list(learner.feature_bins)}: they start again at zero")


def trained_on(model_file: str) -> tuple[Path, tuple[str | None, str | None, str | None]]:
    """The plan file a model was trained on (``models.plan_path``), and its world (:func:`trained_in`); the
    paths as they were given to ``icarus train``, relative to the folder it ran in."""
    from icarus_lang.models import load_model, plan_path

    model = load_model(model_file)
    return plan_path(model, model_file), trained_in(model_file, model)


def trained_in(model_file: str, model=None) -> tuple[str | None, str | None, str | None]:
    """The world a model was trained in, as (--world, --env, --binding); a binding found beside the model."""
    from icarus_lang.errors import ConfigError
    from icarus_lang.models import load_model, located

    trained = (model or load_model(model_file)).world
    for key in ("env", "binding", "factory"):
        if trained.get(key) is not None and not isinstance(trained[key], str):
            raise ConfigError(model_file, f"world.{key}", f"expected a string, found {trained[key]!r}"[:200])
    if trained.get("env") or trained.get("binding"):
        binding = trained.get("binding")
        return None, trained.get("env"), binding and str(located(binding, model_file))
    return trained.get("factory") or "freeway", None, None


def trained_freeway(model, model_file: str):
    """The freeway settings a model was trained in (its ``world.freeway`` table), checked; None if it has none."""
    from icarus_lang.settings import recorded_freeway

    return recorded_freeway(model.world.get("freeway"), model_file, "world.freeway.")


def freeway_for(settings, trained, density: str | None):
    """The freeway a command drives: the one a model was trained in (``trained``; None: the ``--config`` file's,
    ``settings``), at ``--density`` if given."""
    from icarus_lang.freeway.run import parse_density
    from icarus_lang.settings import Settings

    base = settings if trained is None else Settings(trained)
    return base.freeway_at(None if density is None else parse_density(density))


@contextlib.contextmanager
def in_trained_world(model_file: str, trained: tuple[str | None, str | None, str | None]):
    """Plan errors met inside say which world the model chose: the plan given was checked in it."""
    try:
        yield
    except IcarusCheckError as error:
        where = _named(*trained)
        error.note = (f"{model_file} was trained in {where}, so the plan was checked against its names; "
                      "--world, --env or --binding names another world")
        raise


def _named(world: str | None, env_id: str | None = None, binding: str | None = None) -> str:
    """A world as a message names it: the env, else the binding, else the --world factory."""
    return f"the env {env_id}" if env_id else f"the binding {binding}" if binding else f"the world {world}"
