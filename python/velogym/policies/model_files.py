"""What a saved Stable-Baselines3 model was trained with, found in the
folder layouts users have: the observation statistics (``VecNormalize``),
the env kwargs and the algorithm, for ``velogym evaluate`` and ``velogym
stress`` (:func:`~velogym.policies.loading.load_policy` calls :func:`find`).

| layout | how it is recognized | statistics | env kwargs, algorithm |
| --- | --- | --- | --- |
| ``velogym`` (``velogym train``'s folder or one of its checkpoints) | ``velogym.json`` (or ``checkpoint.json``) beside the ``.zip`` | ``vecnormalize.pkl`` beside it, required when the file names a backend that trains with ``VecNormalize`` (``sb3``, ``sbx``) | its ``env_kwargs`` and ``algorithm`` |
| ``rl_zoo`` (``python -m rl_zoo3.train``'s ``logs/<algo>/<env>_<n>/``, any model in it: ``<env>.zip``, ``best_model.zip``, ``rl_model_<n>_steps.zip``) | the folder ``<env>/`` beside the ``.zip`` (``velogym-Ride-v1/``) with ``config.yml`` or ``args.yml`` | ``<env>/vecnormalize.pkl`` when ``config.yml`` says ``normalize`` (then required), else none: as RL Zoo's ``enjoy`` loads it (``rl_zoo3.utils.get_saved_hyperparams``, ``create_test_env``) | ``config.yml``'s ``env_kwargs``, replaced by ``args.yml``'s when not null; ``args.yml``'s ``algo`` |
| ``sb3`` (a plain ``model.save``) | neither | ``vecnormalize.pkl`` beside the ``.zip`` if there is one (a ``.zip`` does not record whether it was trained with ``VecNormalize``: :meth:`ModelFiles.note` says when none was found) | the action mode from the model's action space; the algorithm from its policy class |

:class:`ModelOptions` names them explicitly (``--vecnormalize PATH``,
``--env-kwargs JSON`` of ``evaluate`` and ``stress``): the file instead of
the one found, the env kwargs over those found (as RL Zoo's ``enjoy
--env-kwargs`` updates them). What was used is :attr:`ModelFiles.details`
(recorded in ``results.json`` / ``report.json``) and :meth:`ModelFiles.note`
(printed).

RL Zoo's YAML files are read with a safe loader that only builds the
``OrderedDict`` RL Zoo writes (RL Zoo itself reads them with PyYAML's
unsafe loader); other Python tags are kept as their tag text and never
constructed. A ``normalize`` string is read with ``ast.literal_eval``.
RL Zoo models trained with ``frame_stack``, ``env_wrapper`` or
``vec_env_wrapper`` are refused: evaluate gives a policy the env's own
observations.
"""

from __future__ import annotations

import ast
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from velogym import _core

__all__ = ["LAYOUTS", "ModelFiles", "ModelFilesError", "ModelOptions", "find", "inputs",
           "zoo_env_name"]  # fmt: skip

LAYOUTS = ("velogym", "rl_zoo", "sb3")
#: The metadata files of velogym's layout: ``velogym train``'s final folder, its checkpoints.
VELOGYM_META = ("velogym.json", "checkpoint.json")
VECNORMALIZE = "vecnormalize.pkl"
#: RL Zoo hyperparameters that change what a model observes (refused).
_ZOO_WRAPPERS = ("frame_stack", "env_wrapper", "vec_env_wrapper")
_META_KEYS = ("task", "algorithm", "env_id", "task_version")
TASK_VERSIONS = tuple(int(v) for v in _core.TASK_VERSIONS)


class ModelFilesError(ValueError):
    """A model folder that says one thing and holds another (a ``ValueError``)."""


@dataclass(frozen=True)
class ModelOptions:
    """What a user names explicitly for a ``.zip`` model: ``vecnormalize``, a
    ``VecNormalize`` file; ``env_kwargs``, env kwargs over those found."""

    vecnormalize: str | None = None
    env_kwargs: Mapping[str, Any] | None = None

    def portable(self) -> ModelOptions:
        """The same options with the path made absolute (for another process or node)."""
        path = None if self.vecnormalize is None else str(Path(self.vecnormalize).absolute())
        return ModelOptions(path, None if self.env_kwargs is None else dict(self.env_kwargs))


@dataclass
class ModelFiles:
    """What :func:`find` found for a model."""

    model: Path
    layout: str
    #: The ``VecNormalize`` file to use (None: observations not normalized).
    vecnormalize: Path | None
    #: How it was chosen: ``"--vecnormalize"``, ``"found"``, or why there is none.
    vecnormalize_from: str
    env_kwargs: dict[str, Any]
    #: Where the env kwargs come from (for messages: ``"in DIR/velogym.json"``).
    env_kwargs_from: str
    algorithm: str | None = None
    #: The file that names the algorithm (for messages).
    algorithm_from: str = ""
    #: The metadata file of the ``velogym`` layout (its hints name it).
    meta_path: Path | None = None
    #: The task version it was trained on (``velogym.json``'s ``task_version``; None: not recorded).
    task_version: int | None = None

    @property
    def details(self) -> dict[str, Any]:
        """For ``results.json``: the layout, the statistics used and where the env kwargs come from."""
        return {"layout": self.layout, "vecnormalize": self.vecnormalize is not None,
                "vecnormalize_file": None if self.vecnormalize is None else str(self.vecnormalize),
                "vecnormalize_from": self.vecnormalize_from,
                "env_kwargs_from": self.env_kwargs_from}  # fmt: skip

    def note(self, name: str, env_kwargs: Mapping[str, Any]) -> str:
        """One line saying what was found and used (``env_kwargs``: those the model is evaluated with)."""
        if self.vecnormalize is None:
            stats = f"observations not normalized ({self.vecnormalize_from})"
        else:
            stats = f"observations normalized with {self.vecnormalize} ({self.vecnormalize_from})"
        return (f"model {name} ({self.layout} layout): {stats}; env kwargs "
                f"{json.dumps(dict(env_kwargs), sort_keys=True)} ({self.env_kwargs_from})")  # fmt: skip


def inputs(model: Path, task: str) -> list[Path]:
    """The files :func:`find` may read for ``model`` (an output may not overwrite them)."""
    zoo = model.parent / zoo_env_name(task)
    return [*(model.parent / n for n in (*VELOGYM_META, VECNORMALIZE)),
            *(zoo / n for n in ("config.yml", "args.yml", VECNORMALIZE))]  # fmt: skip


def zoo_env_name(task: str) -> str:
    """RL Zoo's folder name of the task's env (``EnvironmentName``: ``/`` → ``-``)."""
    return f"velogym-{task.capitalize()}-v1"


def _read_json(path: Path) -> dict[str, Any]:
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ModelFilesError(f"{path}: not valid JSON ({err})") from None
    except RecursionError:
        raise ModelFilesError(f"{path}: nested too deeply") from None
    if not isinstance(meta, dict):
        raise ModelFilesError(f"{path}: expected a JSON object")
    return meta


def _yaml_loader() -> Any:
    try:
        import yaml
    except ImportError as err:
        raise ModelFilesError(f"reading RL Zoo's config.yml and args.yml needs PyYAML (pip install "
                              f"pyyaml, which rl-zoo3 installs): {err}") from None  # fmt: skip

    class Loader(yaml.SafeLoader):
        pass

    def ordered(loader: Any, node: Any) -> dict[Any, Any]:
        """RL Zoo's ``yaml.dump(OrderedDict)``: one argument, a list of [key, value] pairs."""
        args = node.value if isinstance(node, yaml.SequenceNode) else None
        pairs = loader.construct_sequence(args[0], deep=True) if args else []
        if (args is None or len(args) > 1 or not isinstance(pairs, list)
                or any(not isinstance(p, list) or len(p) != 2 or not isinstance(p[0], str)
                       for p in pairs)):  # fmt: skip
            raise yaml.constructor.ConstructorError(
                None, None, "expected RL Zoo's OrderedDict of [key, value] pairs", node.start_mark
            )
        return dict(pairs)

    def other(loader: Any, suffix: str, node: Any) -> str:
        return f"!!python/{suffix}"

    Loader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
                           ordered)  # fmt: skip
    Loader.add_multi_constructor("tag:yaml.org,2002:python/", other)
    return Loader


def _read_yaml(path: Path) -> dict[str, Any]:
    import yaml

    loader = _yaml_loader()
    try:
        with path.open(encoding="utf-8") as f:
            doc = yaml.load(f, Loader=loader)  # a safe loader (_yaml_loader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        text = " ".join(str(err).split())  # one line (PyYAML's marks span several)
        raise ModelFilesError(f"{path}: not a readable RL Zoo file ({text})") from None
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ModelFilesError(f"{path}: expected a mapping, got {type(doc).__name__}")
    return doc


def _zoo_folder(model: Path, task: str) -> Path | None:
    """RL Zoo's ``<env>/`` folder beside ``model`` (None if there is none); a
    folder of another velogym task is refused by name."""
    mine = model.parent / zoo_env_name(task)
    if (mine / "config.yml").is_file() or (mine / "args.yml").is_file():
        return mine
    others = sorted(p.name for p in model.parent.glob("velogym-*-v1")
                    if (p / "config.yml").is_file() or (p / "args.yml").is_file())  # fmt: skip
    if others:
        raise ModelFilesError(f"model {model} is in an RL Zoo folder of {', '.join(others)}, not "
                              f"of {zoo_env_name(task)} (velogym/{task.capitalize()}-v1): is it "
                              "a model for another task?")  # fmt: skip
    return None


def _zoo_normalize(config: Path, value: Any) -> bool:
    """Whether RL Zoo's ``normalize`` (a bool, a dict or a dict's text) asks for statistics."""
    if isinstance(value, str):
        try:
            value = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            raise ModelFilesError(f"{config}: normalize = {value!r} is neither true/false nor a "
                                  "dict of VecNormalize's arguments") from None  # fmt: skip
    return bool(value)


def _rl_zoo(model: Path, folder: Path) -> tuple[ModelFiles, bool]:
    """The ``rl_zoo`` layout: files and whether the statistics are required."""
    config_path, args_path = folder / "config.yml", folder / "args.yml"
    config = _read_yaml(config_path) if config_path.is_file() else {}
    args = _read_yaml(args_path) if args_path.is_file() else {}
    wrapped = [k for k in _ZOO_WRAPPERS if config.get(k)]
    if wrapped:
        raise ModelFilesError(f"model {model} was trained with {', '.join(wrapped)} ({config_path}): "
                              "velogym evaluate gives a policy the env's own observations, so a "
                              "model trained on wrapped ones is not supported")  # fmt: skip
    env_kwargs, where = config.get("env_kwargs") or {}, f"in {config_path}"
    if args.get("env_kwargs") is not None:
        env_kwargs, where = args["env_kwargs"], f"in {args_path}"
    if not isinstance(env_kwargs, Mapping):
        raise ModelFilesError(f"model {model}: the env kwargs {where} must be a mapping, got "
                              f"{type(env_kwargs).__name__}")  # fmt: skip
    if not env_kwargs:
        where = f"none in {config_path.name} or {args_path.name} of {folder}"
    if config_path.is_file():
        required = _zoo_normalize(config_path, config.get("normalize", False))
    else:  # get_saved_hyperparams: without config.yml, old runs' obs_rms.pkl says so
        required = (folder / "obs_rms.pkl").is_file()
    algo = args.get("algo")
    files = ModelFiles(model, "rl_zoo", None, "", dict(env_kwargs), where,
                       algorithm=algo if isinstance(algo, str) else None,
                       algorithm_from=f"in {args_path}")  # fmt: skip
    return files, required


def _velogym(model: Path, task: str) -> tuple[ModelFiles, bool] | None:
    """The ``velogym`` layout (None without its metadata file)."""
    from velogym.train.config import CHECKPOINT_FILES

    meta_path = next((model.parent / n for n in VELOGYM_META if (model.parent / n).is_file()), None)
    if meta_path is None:
        return None
    meta = _read_json(meta_path)
    if "task" in meta and meta["task"] != task:
        raise ModelFilesError(f"model {model} was trained on task {meta['task']!r} ({meta_path}), "
                              f"not on {task!r}")  # fmt: skip
    if meta.get("backend") == "sbx":
        raise ModelFilesError(f"model {model} is an SBX (JAX) model ({meta_path} names the backend "
                              f"sbx): evaluate the policy.npz beside it, --policy "
                              f"{model.parent / 'policy.npz'}")  # fmt: skip
    if "env_kwargs" in meta:
        env_kwargs = meta["env_kwargs"]
    else:
        env_kwargs = {k: v for k, v in meta.items() if k not in _META_KEYS}
    algo = meta.get("algorithm")
    version = meta.get("task_version", 1 if "task" in meta else None)
    if version is not None and (isinstance(version, bool) or version not in TASK_VERSIONS):
        raise ModelFilesError(f"{meta_path}: task_version = {version!r} is not one of "
                              f"{list(TASK_VERSIONS)}")  # fmt: skip
    files = ModelFiles(model, "velogym", None, "", env_kwargs, f"in {meta_path}",
                       algorithm=None if algo is None else str(algo),
                       algorithm_from=f"in {meta_path}", meta_path=meta_path,
                       task_version=version)  # fmt: skip
    return files, VECNORMALIZE in CHECKPOINT_FILES.get(str(meta.get("backend")), ())


def find(model: Path, task: str, options: ModelOptions | None = None) -> ModelFiles:
    """What the model at ``model`` was trained with (see the module docs):
    :class:`ModelFilesError` when a folder says the model was trained with
    statistics that are not there, or names another task. The env kwargs
    are returned as found (the evaluation contract is applied by the caller)."""
    options = options or ModelOptions()
    found = _velogym(model, task)
    stats_dir = model.parent
    if found is None and (zoo := _zoo_folder(model, task)) is not None:
        found, stats_dir = _rl_zoo(model, zoo), zoo
    if found is None:
        found = (ModelFiles(model, "sb3", None, "", {}, "none beside the model"), False)
    files, required = found
    expected = stats_dir / VECNORMALIZE
    if options.vecnormalize is not None:
        files.vecnormalize, files.vecnormalize_from = Path(options.vecnormalize), "--vecnormalize"
        if not files.vecnormalize.is_file():
            raise ModelFilesError(f"--vecnormalize {options.vecnormalize}: no such file (give the "
                                  "VecNormalize .pkl the model was trained with)")  # fmt: skip
    elif files.layout == "rl_zoo" and not required:  # RL Zoo's enjoy: no statistics then
        files.vecnormalize_from = f"{stats_dir / 'config.yml'} does not say normalize"
    elif expected.is_file():
        files.vecnormalize, files.vecnormalize_from = expected, "found"
    elif required:
        why = (f"{files.meta_path} names a backend trained with VecNormalize"
               if files.layout == "velogym" else f"{stats_dir / 'config.yml'} says normalize")  # fmt: skip
        raise ModelFilesError(f"model {model} was trained with normalized observations ({why}), "
                              f"but {expected} does not exist: give the statistics with "
                              "--vecnormalize PATH")  # fmt: skip
    else:
        files.vecnormalize_from = f"no {expected}"
    if options.env_kwargs is not None:
        if not isinstance(files.env_kwargs, Mapping):
            raise ModelFilesError(f"model {model}: the env kwargs {files.env_kwargs_from} must be a "
                                  f"dict, got {type(files.env_kwargs).__name__}")  # fmt: skip
        over = " with --env-kwargs over them"
        files.env_kwargs_from = (
            files.env_kwargs_from + over if files.env_kwargs else "of --env-kwargs"
        )
        files.env_kwargs = {**files.env_kwargs, **options.env_kwargs}
    return files
