"""Trained Stable-Baselines3 policies as small numpy files: no PyTorch needed to act.

:func:`~velogym.policies.mlp_export.export` writes the actor of a trained SB3 PPO or SAC ``MlpPolicy``
and the observation statistics of its ``VecNormalize`` into one ``.npz``;
:meth:`MlpPolicy.load` runs it in numpy with SB3's ``predict`` signature, so
``velogym evaluate --policy policy.npz`` (and any code that calls
``predict``) uses it like the model::

    from velogym import mlp_policy

    mlp_policy.export("run/model.zip", "run/vecnormalize.pkl", "run/policy.npz")  # needs SB3
    policy = mlp_policy.MlpPolicy.load("run/policy.npz")                        # numpy only
    actions, _ = policy.predict(obs)            # one observation (dim,) or a batch (n, dim)

:func:`~velogym.train.rllib.export` writes the actor of an RLlib PPO RLModule in
the same format (:func:`~velogym.policies.mlp_export.contents` and
:func:`~velogym.policies.mlp_export.write` are the shared parts).

The deterministic action, as SB3's ``predict(obs, deterministic=True)``
computes it:

| algorithm, action space | action |
| --- | --- |
| PPO, ``Box`` | the Gaussian's mean, clipped to the Box |
| PPO, ``Discrete`` | the argmax of the logits |
| PPO, ``MultiDiscrete`` | the argmax of each head's logits |
| SAC, ``Box`` | ``tanh`` of the mean, rescaled from [-1, 1] to the Box |

Observations first go through the ``VecNormalize`` statistics exactly as
SB3 applies them (float64, ``clip((obs - mean) / sqrt(var + epsilon),
-clip_obs, clip_obs)``), then the MLP runs in float32 as PyTorch does; the
actions agree with the SB3 model's to about 1e-7 (continuous) and exactly
(discrete), checked in ``tests/test_mlp_policy.py``.

The file holds ``header`` (UTF-8 JSON as uint8: ``format``, ``version``,
``task``, ``algorithm``, ``env_kwargs``, ``activation``, ``layers`` — the
``[in, out]`` shape of each linear layer, the last one the action head —,
``action_space``, ``observation_space``, ``output``, ``obs_normalization``),
the float32 arrays ``W0, b0, W1, b1, ...`` (``W`` of shape ``[out, in]`` as
in ``torch.nn.Linear``) and, when observations are normalized, the float64
``obs_mean`` and ``obs_var``. It is read with ``allow_pickle=False``: a
policy file cannot run code.

Loading is bounded and checked before anything is used
(:meth:`MlpPolicy.load`):

| what | limit |
| --- | --- |
| every array's declared size (its ``.npy`` header's shape and dtype, read before its data) | at most :data:`MAX_ARRAY_BYTES` (256 MiB) together, the header at most :data:`MAX_HEADER_BYTES` (1 MiB), at most :data:`MAX_ARRAYS` arrays; only the arrays named above are read |
| arrays | numeric dtypes only; the weights, biases and ``obs_mean`` finite, ``obs_var`` finite and at least 0 |
| the header | every field of its type and range: at most :data:`MAX_LAYERS` layers of 1 to :data:`MAX_WIDTH` units, finite action bounds with low ≤ high, ``clip`` and ``epsilon`` finite and positive, ... |

Anything else is an :class:`MlpPolicyError` naming the file and the field.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from velogym import _core
from velogym._jsonsafe import _short_repr

__all__ = ["ACTIVATIONS", "FORMAT", "MlpPolicy", "MlpPolicyError"]

FORMAT = "velogym-mlp-policy"
VERSION = 1
#: The declared sizes of a policy file's arrays together (bytes): far above
#: any MLP velogym trains (a few MB), far below a machine's memory.
MAX_ARRAY_BYTES = 256 * 2**20
#: The header's size (bytes).
MAX_HEADER_BYTES = 2**20
#: Arrays in a policy file (its layers' two each and a few more).
MAX_ARRAYS = 1024
#: Layers (the action head included).
MAX_LAYERS = 64
#: Units per layer.
MAX_WIDTH = 65_536


class MlpPolicyError(ValueError):
    """A policy file that cannot be read, or a model that cannot be exported."""


def _leaky_relu(x: np.ndarray) -> np.ndarray:
    return np.where(x >= 0, x, np.float32(0.01) * x).astype(x.dtype, copy=False)


def _elu(x: np.ndarray) -> np.ndarray:
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0))).astype(x.dtype, copy=False)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return (1 / (1 + np.exp(-x))).astype(x.dtype, copy=False)


#: Hidden-layer activations by name (PyTorch's ``nn`` class, lower case).
ACTIVATIONS = {
    "tanh": np.tanh,
    "relu": lambda x: np.maximum(x, 0),
    "leakyrelu": _leaky_relu,
    "elu": _elu,
    "sigmoid": _sigmoid,
    "identity": lambda x: x,
}

_OUTPUTS = ("gaussian_mean_clip", "tanh_squash", "argmax", "multi_argmax")
_TASKS = ("cadence", "shift", "ride")
TASK_VERSIONS = tuple(int(v) for v in _core.TASK_VERSIONS)


# ---------------------------------------------------------------------------
# reading a file: sizes first, then the header, then the arrays it needs


def _declared_arrays(path: str) -> dict[str, int]:
    """``{name: declared bytes}`` of the arrays in the ``.npz`` at ``path``,
    from each ``.npy`` header (shape and dtype) without reading any data;
    :class:`MlpPolicyError` when they exceed the budget, or an array is not
    of a numeric dtype."""
    import zipfile

    sizes: dict[str, int] = {}
    with zipfile.ZipFile(path) as archive:
        members = archive.infolist()
        if len(members) > MAX_ARRAYS:
            raise MlpPolicyError(f"{path} holds {len(members)} arrays; a policy file may hold at "
                                 f"most {MAX_ARRAYS}")  # fmt: skip
        for info in members:
            key = info.filename.removesuffix(".npy")
            with archive.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise MlpPolicyError(f"{path}: array {key} has .npy format version "
                                         f"{version}; expected 1.0 or 2.0")  # fmt: skip
            if dtype.kind not in "fiub" or dtype.hasobject:
                raise MlpPolicyError(f"{path}: array {key} has dtype {dtype}; expected a real "
                                     "number dtype")  # fmt: skip
            sizes[key] = math.prod(shape) * dtype.itemsize
    header = sizes.get("header", 0)
    if header > MAX_HEADER_BYTES:
        raise MlpPolicyError(f"{path}: the header is {header} bytes; at most {MAX_HEADER_BYTES} "
                             "are read")  # fmt: skip
    total = sum(sizes.values())
    if total > MAX_ARRAY_BYTES:
        largest = max(sizes, key=sizes.__getitem__)
        raise MlpPolicyError(f"{path}: its arrays declare {total} bytes (the largest, {largest}, "
                             f"{sizes[largest]}); a policy file may hold at most "
                             f"{MAX_ARRAY_BYTES} bytes (velogym.mlp_policy.MAX_ARRAY_BYTES)")  # fmt: skip
    return sizes


def _parse_header(path: str, raw: np.ndarray) -> dict[str, Any]:
    """The JSON header (format and version checked), or :class:`MlpPolicyError`."""
    try:
        header = json.loads(np.asarray(raw, dtype=np.uint8).tobytes().decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as err:
        raise MlpPolicyError(f"{path}: the header is not valid JSON ({err})") from None
    except RecursionError:
        raise MlpPolicyError(f"{path}: the header is nested too deeply") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        shown = header.get("format") if isinstance(header, dict) else None
        raise MlpPolicyError(f"{path} is not a velogym policy file (format {_short_repr(shown)})")
    try:
        _int(header.get("version", 0), "version", 0, VERSION)
    except MlpPolicyError as err:
        raise MlpPolicyError(
            f"{path}: {err} (this velogym reads up to version {VERSION})"
        ) from None
    return header


def _wanted_arrays(header: Mapping[str, Any] | None) -> list[str]:
    """The arrays a header needs: ``W<k>``, ``b<k>`` per layer, the
    observation statistics (unknown or malformed layers: none, the header's
    check names the problem)."""
    if header is None:
        return []
    layers = header.get("layers")
    count = len(layers) if isinstance(layers, list) else 0
    names = [f"{p}{k}" for k in range(min(count, MAX_LAYERS)) for p in ("W", "b")]
    return [*names, "obs_mean", "obs_var"]


# ---------------------------------------------------------------------------
# running it (numpy only)


def _int(value: Any, name: str, lo: int, hi: int) -> int:
    """``value`` if it is a JSON integer in ``[lo, hi]``, else :class:`MlpPolicyError`."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise MlpPolicyError(f"{name} = {_short_repr(value)} must be an integer in [{lo}, {hi}]")
    return value


def _positive(value: Any, name: str) -> float:
    """``value`` if it is a finite number > 0, else :class:`MlpPolicyError`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MlpPolicyError(f"{name} = {_short_repr(value)} must be a finite number > 0")
    if not (math.isfinite(value) and value > 0):
        raise MlpPolicyError(f"{name} = {_short_repr(value)} must be a finite number > 0")
    return float(value)


def _numbers(value: Any, name: str, n: int) -> np.ndarray:
    """``value`` as float64 if it is a list of ``n`` finite numbers, else :class:`MlpPolicyError`."""
    if (not isinstance(value, list) or len(value) != n
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):  # fmt: skip
        raise MlpPolicyError(f"{name} = {_short_repr(value)} must be a list of {n} numbers")
    array = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(array)):
        raise MlpPolicyError(f"{name} = {_short_repr(value)} holds a NaN or an infinity")
    return array


def _dict(value: Any, name: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise MlpPolicyError(f"{name} = {_short_repr(value)} must be a JSON object")
    return dict(value)


def _choice(value: Any, name: str, allowed: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise MlpPolicyError(f"{name} = {_short_repr(value)} must be one of {sorted(allowed)}")
    return value


def _array(arrays: Mapping[str, np.ndarray], key: str, shape: tuple[int, ...]) -> np.ndarray:
    """The array ``key`` if present, numeric, of ``shape`` and finite."""
    a = arrays.get(key)
    if a is None:
        raise MlpPolicyError(f"array {key} is missing")
    if a.dtype.kind not in "fiu":
        raise MlpPolicyError(f"array {key} has dtype {a.dtype}; expected a real number dtype")
    if a.shape != shape:
        raise MlpPolicyError(f"array {key} has shape {a.shape}; the header needs {shape}")
    if not np.all(np.isfinite(a)):
        raise MlpPolicyError(f"array {key} holds a NaN or an infinity")
    return a


class MlpPolicy:
    """An exported actor MLP with SB3's ``predict`` signature (numpy only).

    The header and the arrays are checked field by field (see the module
    docs); anything out of type or range raises :class:`MlpPolicyError`."""

    def __init__(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> None:
        self.header = dict(header)
        task = header.get("task")
        self.task: str | None = None if task is None else _choice(task, "task", _TASKS)
        version = header.get("task_version", 1 if task is not None else None)
        if version is not None and (isinstance(version, bool) or version not in TASK_VERSIONS):
            raise MlpPolicyError(f"task_version = {_short_repr(version)} must be one of "
                                 f"{list(TASK_VERSIONS)}")  # fmt: skip
        #: The task version it was trained on (``velogym/<Task>-v<N>``; a file without
        #: ``task_version`` but with a task is v1's; None: neither recorded).
        self.task_version: int | None = version
        algorithm = header.get("algorithm")
        if algorithm is not None and not isinstance(algorithm, str):
            raise MlpPolicyError(f"algorithm = {_short_repr(algorithm)} must be a string")
        self.algorithm: str | None = algorithm
        #: The env kwargs it was trained with (``velogym evaluate`` uses them).
        self.env_kwargs: dict[str, Any] = _dict(
            {} if header.get("env_kwargs") is None else header["env_kwargs"], "env_kwargs"
        )
        self._act = ACTIVATIONS[_choice(header.get("activation"), "activation", list(ACTIVATIONS))]
        self._layers(header.get("layers"), arrays)
        self._observations(header, arrays)
        self.output = _choice(header.get("output"), "output", _OUTPUTS)
        self._actions(_dict(header.get("action_space"), "action_space"))

    def _layers(self, layers: Any, arrays: Mapping[str, np.ndarray]) -> None:
        if not isinstance(layers, list) or not 1 <= len(layers) <= MAX_LAYERS:
            raise MlpPolicyError(f"layers = {_short_repr(layers)} must be a list of 1 to "
                                 f"{MAX_LAYERS} [in, out] pairs")  # fmt: skip
        self.weights: list[np.ndarray] = []
        self.biases: list[np.ndarray] = []
        previous = None
        for k, shape in enumerate(layers):
            if not isinstance(shape, list) or len(shape) != 2:
                raise MlpPolicyError(f"layers[{k}] = {_short_repr(shape)} must be [in, out]")
            n_in, n_out = (_int(v, f"layers[{k}][{j}]", 1, MAX_WIDTH) for j, v in enumerate(shape))
            if previous is not None and n_in != previous:
                raise MlpPolicyError(
                    f"layer {k} takes {n_in} inputs, layer {k - 1} gives {previous}"
                )
            w = _array(arrays, f"W{k}", (n_out, n_in))
            b = _array(arrays, f"b{k}", (n_out,))
            previous = n_out
            self.weights.append(np.ascontiguousarray(w.T, dtype=np.float32))  # [in, out]
            self.biases.append(np.asarray(b, dtype=np.float32))
        self.obs_dim = int(layers[0][0])
        self.n_out = int(layers[-1][1])

    def _observations(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> None:
        space = header.get("observation_space")
        obs = _dict({} if space is None else space, "observation_space")
        shape = obs.get("shape", [self.obs_dim])
        if shape != [self.obs_dim]:
            raise MlpPolicyError(f"observation_space.shape = {_short_repr(shape)} does not match "
                                 f"the first layer's {self.obs_dim} inputs")  # fmt: skip
        self.observation_shape = (self.obs_dim,)
        if "low" in obs or "high" in obs:
            low = _numbers(obs.get("low"), "observation_space.low", self.obs_dim)
            high = _numbers(obs.get("high"), "observation_space.high", self.obs_dim)
            if np.any(low > high):
                raise MlpPolicyError("observation_space.low is above observation_space.high")
        norm = header.get("obs_normalization")
        self.obs_mean = self.obs_var = None
        if norm is not None:
            norm = _dict(norm, "obs_normalization")
            self.clip_obs = _positive(norm.get("clip"), "obs_normalization.clip")
            self.epsilon = _positive(norm.get("epsilon"), "obs_normalization.epsilon")
            self.obs_mean = np.asarray(_array(arrays, "obs_mean", (self.obs_dim,)), np.float64)
            self.obs_var = np.asarray(_array(arrays, "obs_var", (self.obs_dim,)), np.float64)
            if np.any(self.obs_var < 0):
                raise MlpPolicyError(f"array obs_var holds a negative variance "
                                     f"({float(self.obs_var.min())!r})")  # fmt: skip

    def _actions(self, space: dict[str, Any]) -> None:
        self.action_kind = _choice(space.get("kind"), "action_space.kind",
                                   ("box", "discrete", "multi_discrete"))  # fmt: skip
        if self.action_kind == "box":
            shape = space.get("shape")
            if not isinstance(shape, list) or not 1 <= len(shape) <= 8:
                raise MlpPolicyError(f"action_space.shape = {_short_repr(shape)} must be a list "
                                     "of 1 to 8 sizes")  # fmt: skip
            self.action_shape = tuple(_int(v, "action_space.shape", 1, MAX_WIDTH) for v in shape)
            expected = math.prod(self.action_shape)
            low = _numbers(space.get("low"), "action_space.low", expected)
            high = _numbers(space.get("high"), "action_space.high", expected)
            if np.any(low > high):
                raise MlpPolicyError("action_space.low is above action_space.high")
            self.low = low.astype(np.float32).reshape(self.action_shape)
            self.high = high.astype(np.float32).reshape(self.action_shape)
            if self.output not in ("gaussian_mean_clip", "tanh_squash"):
                raise MlpPolicyError(f"output {self.output!r} does not fit a Box action space")
        elif self.action_kind == "discrete":
            self.n = _int(space.get("n"), "action_space.n", 1, MAX_WIDTH)
            self.start = _int(space.get("start", 0), "action_space.start", -(2**31), 2**31)
            self.action_shape = ()
            expected = self.n
            if self.output != "argmax":
                raise MlpPolicyError(f"output {self.output!r} does not fit a Discrete action space")
        else:
            nvec = space.get("nvec")
            if not isinstance(nvec, list) or not 1 <= len(nvec) <= MAX_WIDTH:
                raise MlpPolicyError(f"action_space.nvec = {_short_repr(nvec)} must be a list of "
                                     "1 or more sizes")  # fmt: skip
            self.nvec = [_int(v, "action_space.nvec", 1, MAX_WIDTH) for v in nvec]
            self.action_shape = (len(self.nvec),)
            self.splits = np.cumsum(self.nvec)[:-1]
            expected = int(sum(self.nvec))
            if self.output != "multi_argmax":
                raise MlpPolicyError(f"output {self.output!r} does not fit a MultiDiscrete "
                                     "action space")  # fmt: skip
        if self.n_out != expected:
            raise MlpPolicyError(f"the last layer gives {self.n_out} outputs, the action space "
                                 f"needs {expected}")  # fmt: skip

    # -- loading -----------------------------------------------------------

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> MlpPolicy:
        """Read a policy file written by :func:`~velogym.policies.mlp_export.export` (no pickle, no torch):
        the arrays' declared sizes are checked against the budget before any
        is read, and only the arrays the header needs are read."""
        name = os.fspath(path)
        try:
            declared = _declared_arrays(name)
            with np.load(path, allow_pickle=False) as data:
                raw = data["header"] if "header" in declared else None
                header = None if raw is None else _parse_header(name, raw)
                wanted = _wanted_arrays(header)
                arrays = {k: data[k] for k in wanted if k in declared}
        except MlpPolicyError:
            raise
        except FileNotFoundError:
            raise MlpPolicyError(f"policy file {name} does not exist") from None
        except Exception as err:
            raise MlpPolicyError(f"{name} is not a readable policy file (.npz): "
                                 f"{type(err).__name__}: {err}") from None  # fmt: skip
        if header is None:
            raise MlpPolicyError(f"{name} has no header: not a velogym policy file")
        try:
            return cls(header, arrays)
        except MlpPolicyError as err:
            raise MlpPolicyError(f"{name}: {err}") from None

    # -- acting ------------------------------------------------------------

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The observations as the network sees them (VecNormalize's formula)."""
        if self.obs_mean is None:
            return obs
        return np.clip((obs - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon),
                       -self.clip_obs, self.clip_obs)  # fmt: skip

    def forward(self, obs: np.ndarray) -> np.ndarray:
        """The raw outputs of the last layer for a batch ``(n, dim)`` (float32)."""
        x = np.asarray(self.normalize(obs)).astype(np.float32)
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = x @ w + b
            if k < last:
                x = self._act(x)
        return x

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """SB3's ``predict``: ``(actions, None)`` for one observation ``(dim,)``
        or a batch ``(n, dim)``; only the deterministic action exists here."""
        if not deterministic:
            raise ValueError("an exported MLP policy acts deterministically only "
                             "(deterministic=False is not supported)")  # fmt: skip
        obs = np.asarray(observation)
        single = obs.shape == self.observation_shape
        if single:
            obs = obs[None]
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"expected an observation of shape ({self.obs_dim},) or a batch "
                             f"(n, {self.obs_dim}), got shape {np.shape(observation)}")  # fmt: skip
        out = self.forward(obs)
        if self.output == "gaussian_mean_clip":
            actions = np.clip(out.reshape((-1, *self.action_shape)), self.low, self.high)
        elif self.output == "tanh_squash":
            a = np.tanh(out).reshape((-1, *self.action_shape))
            actions = self.low + np.float32(0.5) * (a + np.float32(1.0)) * (self.high - self.low)
            actions = actions.astype(np.float32)
        elif self.output == "argmax":
            actions = np.argmax(out, axis=1).astype(np.int64) + self.start
        else:
            heads = np.split(out, self.splits, axis=1)
            actions = np.stack([np.argmax(h, axis=1) for h in heads], axis=1).astype(np.int64)
        if single:
            actions = actions[0]
        return actions, None

    def __repr__(self) -> str:
        sizes = [int(w.shape[0]) for w in self.weights] + [int(self.weights[-1].shape[1])]
        return (f"MlpPolicy({self.algorithm} for {self.task}, {'-'.join(map(str, sizes))}, "
                f"{self.header.get('activation')}, {self.action_kind})")  # fmt: skip
