"""The former home of the ``.npz`` policy format, now :mod:`velogym.policies.mlp`
(reading it, numpy only) and :mod:`velogym.policies.mlp_export` (writing it from an
SB3 model); ``velogym.mlp_policy`` keeps every name it had."""

from velogym.policies.mlp import (  # noqa: F401  (and the other names it had)
    ACTIVATIONS,
    FORMAT,
    MAX_ARRAY_BYTES,
    MAX_ARRAYS,
    MAX_HEADER_BYTES,
    MAX_LAYERS,
    MAX_WIDTH,
    VERSION,
    MlpPolicy,
    MlpPolicyError,
)
from velogym.policies.mlp_export import (  # noqa: F401
    _load_model,
    _sequential,
    actor_layers,
    contents,
    discrete_output,
    export,
    from_model,
    write,
)

__all__ = ["ACTIVATIONS", "FORMAT", "MlpPolicy", "MlpPolicyError", "contents", "export", "from_model",
           "write"]  # fmt: skip
