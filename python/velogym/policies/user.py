"""Loading a user's policy: ``module:attr`` or ``path/file.py:attr``, an object
with ``predict(obs, ...)`` or a factory of one."""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
from pathlib import Path
from typing import Any

from velogym.policies.errors import PolicyLoadError, _user_code_error
from velogym.policies.source import PolicySource


def _import_attr(spec: str) -> Any:
    module_part, _, attr_path = spec.rpartition(":")
    if not module_part or not attr_path:
        raise PolicyLoadError(f"policy {spec!r}: expected module:attr or path/to/file.py:attr")
    is_file = module_part.endswith(".py") or "/" in module_part or os.sep in module_part
    try:
        if is_file:
            file = Path(module_part)
            if not file.is_file():
                raise PolicyLoadError(f"policy {spec!r}: file {module_part} does not exist")
            mod_name = f"_velogym_user_policy_{abs(hash(str(file.resolve())))}"
            loader_spec = importlib.util.spec_from_file_location(mod_name, file)
            if loader_spec is None or loader_spec.loader is None:
                raise PolicyLoadError(f"policy {spec!r}: cannot import {module_part}")
            module = importlib.util.module_from_spec(loader_spec)
            sys.modules[mod_name] = module
            try:
                loader_spec.loader.exec_module(module)
            except BaseException:
                sys.modules.pop(mod_name, None)
                raise
        else:
            if os.getcwd() not in sys.path and "" not in sys.path:
                sys.path.append(os.getcwd())
            module = importlib.import_module(module_part)
    except PolicyLoadError:
        raise
    except BaseException as err:
        if not _user_code_error(err):
            raise
        raise PolicyLoadError(
            f"policy {spec!r}: importing {module_part} failed: {type(err).__name__}: {err}"
        ) from None
    obj: Any = module
    for part in attr_path.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise PolicyLoadError(
                f"policy {spec!r}: {module_part} has no attribute {attr_path!r}"
            ) from None
    return obj


def _required_positional(fn: Any) -> int | None:
    """Number of required positional parameters of ``fn`` (None: unknown)."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return None
    return sum(
        1
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty
    )


def _user_policy(spec: str) -> PolicySource:
    obj = _import_attr(spec)
    env_kwargs = getattr(obj, "env_kwargs", None)
    if env_kwargs is None:
        env_kwargs = {}
    is_instance = not inspect.isclass(obj) and callable(getattr(obj, "predict", None))
    if not is_instance and not callable(obj):
        raise PolicyLoadError(
            f"policy {spec!r} is neither an object with predict(obs, ...) nor a factory of one"
        )

    def build(vec_env: Any):
        if is_instance:
            policy = obj
        else:
            required = _required_positional(obj)
            try:
                if required == 0:
                    policy = obj()
                elif required == 1:
                    policy = obj(vec_env)
                elif required is None:
                    try:
                        policy = obj()
                    except TypeError:
                        policy = obj(vec_env)
                else:
                    raise PolicyLoadError(
                        f"policy {spec!r}: a factory must take no argument or the vector env, "
                        f"this one takes {required}"
                    )
            except PolicyLoadError:
                raise
            except BaseException as err:
                if not _user_code_error(err):
                    raise
                raise PolicyLoadError(
                    f"policy {spec!r}: building it failed: {type(err).__name__}: {err}"
                ) from None
        if not callable(getattr(policy, "predict", None)):
            raise PolicyLoadError(
                f"policy {spec!r}: the factory returned {type(policy).__name__}, "
                "which has no predict(obs, ...) method"
            )
        return policy, None

    details = {"object": type(obj).__name__ if is_instance else getattr(obj, "__name__", "")}
    return PolicySource(spec, "user", env_kwargs, details, build,
                        env_kwargs_from="of its env_kwargs attribute")  # fmt: skip
