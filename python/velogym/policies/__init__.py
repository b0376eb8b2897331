"""Policies: the thesis's baselines (:mod:`velogym.policies.baselines`),
loading a policy by name, file or import path (:mod:`velogym.policies.loading`),
the torch-free MLP format (:mod:`velogym.policies.mlp`) and the files beside a
model (:mod:`velogym.policies.model_files`). The shipped agents' data is in
:mod:`velogym.agents`.

``velogym.policies`` keeps every name the former module ``velogym/policies.py`` had.
"""

from velogym.envs.actions import flatten_action as flatten_action
from velogym.policies.actor import Actor as Actor
from velogym.policies.errors import PolicyError as PolicyError
from velogym.policies.errors import PolicyLoadError as PolicyLoadError
from velogym.policies.errors import PolicyStepError as PolicyStepError
from velogym.policies.loading import *  # noqa: F403
from velogym.policies.loading import BASELINE_ENV_KWARGS as BASELINE_ENV_KWARGS
from velogym.policies.loading import __all__  # noqa: F401
from velogym.policies.loading import known_policies_text as known_policies_text
from velogym.policies.model_files import ModelOptions as ModelOptions
from velogym.policies.source import POLICY_ENV_KWARGS as POLICY_ENV_KWARGS
from velogym.policies.source import PolicySource as PolicySource
from velogym.policies.source import split_policy_env_kwargs as split_policy_env_kwargs
