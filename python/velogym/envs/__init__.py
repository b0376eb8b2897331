"""The environments: the single envs (:mod:`velogym.envs.tasks`, with the
tasks' version history), the native vector envs (:mod:`velogym.envs.vector`) and
the actions' checks (:mod:`velogym.envs.actions`).

``velogym.envs`` is also the gymnasium entry point (``velogym.envs:RideEnv``)
and keeps every name the former module ``velogym/envs.py`` had.
"""

from velogym.envs.actions import flatten_action as flatten_action
from velogym.envs.tasks import RENDER_MODES as RENDER_MODES
from velogym.envs.tasks import CadenceEnv as CadenceEnv
from velogym.envs.tasks import RideEnv as RideEnv
from velogym.envs.tasks import ShiftEnv as ShiftEnv
from velogym.envs.tasks import VelogymEnv as VelogymEnv
from velogym.envs.tasks import build_config as build_config
from velogym.envs.tasks import check_count as check_count
from velogym.envs.tasks import check_seed as check_seed
from velogym.envs.tasks import core_spaces as core_spaces
from velogym.envs.tasks import dumps as dumps
from velogym.envs.tasks import options_json as options_json
from velogym.envs.tasks import stats_dict as stats_dict
from velogym.envs.tasks import status_line as status_line
