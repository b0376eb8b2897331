"""Gymnasium environments over the thesis's bicycle model.

The dynamics, rider model, reward, episode end and random draws all live in
Rust (``velogym_core::env``); these classes build the spaces from the core's
layouts and convert arrays. ``import velogym`` registers:

| id | class | agent controls |
| --- | --- | --- |
| ``velogym/Cadence-v1`` | :class:`CadenceEnv` | pedal-force change, fixed gear |
| ``velogym/Shift-v1`` | :class:`ShiftEnv` | shift; a rider model supplies the force |
| ``velogym/Ride-v1`` | :class:`RideEnv` | both |
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from velogym import _core
from velogym._jsonsafe import dumps
from velogym.envs.actions import F32, F64, flatten_action, short_repr

RENDER_MODES = ["ansi", "rgb_array"]

_COMMON_DOC = """
    ## Observation space

    ``Box(float32)``, the same layout for all three tasks, every value clipped
    into its bounds. With ``normalize=True`` each entry is mapped to
    ``(x - center) / scale`` with typical values of a ride (not the outer
    bounds), and the Box to the image of the bounds.

    | index | name | unit | low | high | center | scale |
    | --- | --- | --- | --- | --- | --- | --- |
    | 0 | cadence | rpm | 0 | 300 | 90 | 30 |
    | 1 | cadence rate (filtered, thesis eq 3-1) | rpm/s | -300 | 300 | 0 | 30 |
    | 2 | speed | m/s | 0 | 40 | 8 | 4 |
    | 3 | grade at the rider | rise/run | -0.5 | 0.5 | 0 | 0.05 |
    | 4 | target cadence | rpm | 0 | 200 | 90 | 20 |
    | 5 | gear (1 = largest cog) | gear | 1 | 8 | 4.5 | 3.5 |
    | 6 | force fraction (pedal force / rider weight) | 1 | 0 | 1 | 0.5 | 0.5 |
    | 7 | target power | W | 0 | 2000 | 200 | 100 |
    | 8 | cadence error (target - cadence) | rpm | -300 | 300 | 0 | 10 |
    | 9 | time since the last shift (v2; 10 before any) | s | 0 | 10 | 5 | 5 |
    | 10 | last shift's direction (v2; +1 harder, -1 easier, 0 none) | 1 | -1 | 1 | 0 | 1 |
    | 9(+2)+k | grade ``lookahead_m[k]`` metres ahead | rise/run | -0.5 | 0.5 | 0 | 0.05 |

    v2 observes the shift history and the grade 10, 30, 60 and 120 m ahead: 15
    entries (v1: 9); the three optional error observations below add one each, last.

    ## Rewards

    Each step earns its quality ``q`` in [0, 1], reduced by the control costs
    ``c``: ``r = q (1 - c)``, reported term by term in ``info``
    (``reward_cadence`` ...). ``q = (w_cadence q_c + w_power q_p) / (w_cadence
    + w_power)`` with ``q_c = 1 - min(abs(target - cadence) / 20 rpm, 1)`` and
    ``q_p = 1 - min(abs(P_rider - P_target) / P_target, 1)``.

    | term | formula | v1 | v2 |
    | --- | --- | --- | --- |
    | cadence | w_cadence q_c / (w_cadence + w_power) | w_cadence 1 | same |
    | power | w_power q_p / (w_cadence + w_power) | w_power: Ride 0.5, else 0 | same |
    | shift | -k * shift_cost * abs(gears actually shifted) | 0.05 | 5 |
    | shift_recency | -k * shift_cost * gears * shift_recency_cost * exp(-dt / 2 s), dt since the previous shift | 0 | 2 |
    | reversal | -k * reversal_cost for a shift undoing one made at most 2 s before | 0 | 10 |
    | force | -k * force_cost * abs(force change applied by the agent), -k * force_ceiling_cost at full force (0 in Shift) | 0.2, 0 | 1, 0 |
    | stall | -stall_penalty when the episode ends by stalling | 0 | 0 |
    | finish | at the course's end: the steps left to ``max_episode_steps`` at the episode's mean reward | | |

    v1 charges the costs as shares of the step's quality (``k = q``,
    ``reward={"costs": "quality_share"}``): rewards in [0, 1], and a shift
    costs at most a twentieth of one 0.1 s step, so bursts, gear hunting
    and a force sawtooth cost almost nothing. v2 charges them in step-rewards
    (``k = 1``, ``"costs": "absolute"``): a shift costs half a second of
    riding, twice that again right after another, a reversal within 2 s ten
    steps more, and dithering the force by +-x every step 2x a step. Every
    v2 cost depends only on the action and the observed shift history.

    Stalling forfeits every step left; a finished ride scores ``max_episode_steps x`` its mean.

    ## Minimum dwell, action masks and cost

    ``min_shift_interval_s`` (0 to 60 s, default 0: none) turns a shift asked
    for less than that after the last one into no shift, reported as
    ``info["shift_blocked"] = 1``. ``env.action_masks()`` (and the vector
    env's, an ``(N, K)`` array; sb3-contrib's ``MaskablePPO`` calls it) gives
    the allowed actions as int8, each discrete component's choices in order
    (Ride ``multi_discrete``: 21 force levels, then 5 shifts); with a dwell on,
    ``info["action_mask"]`` holds it too, as Taxi-v3 does. ``info["cost"]`` is
    the step's constrained-RL cost (Safety-Gymnasium's): 1 for a shift less
    than 1 s after the previous one (chatter) plus 1 for a reversal in 2 s. ``info["target_feasible"]`` says whether some gear
    could hold the target at that grade and wind with at most full force.

    ## Starting state

    Each reset draws a random elevation profile (2-5 km of flats, climbs,
    descents and rollers, abs(grade) <= 0.12), a wind (steady -4..4 m/s,
    Ornstein-Uhlenbeck gusts with sigma 0-1.5 m/s, a drifting mean), a rider
    of 55-100 kg, a target cadence of 70-110 rpm, a target power of 100-300 W,
    a roadster, sports or racing bike, chainring 32 or 42, a start speed of
    2-8 m/s, the gear nearest the target cadence and the force of a rider
    holding the target power. ``reset(options=...)`` fixes any part:
    ``course`` (a scenario-file course: constant, ramp, profile or gpx), ``wind``
    (a scenario-file wind), ``rider_mass_kg``, ``target_cadence_rpm``, ``target_power_w``, ``preset``,
    ``initial_speed_mps``, ``gear``, ``force_fraction``, ``front_teeth``.
    Unknown keys raise ValueError. ``reset(seed=s)`` reseeds the env's Rust
    stream from ``s``; ``reset()`` continues it.

    ## Episode end

    | reason (``info["end_reason"]``) | when | flag |
    | --- | --- | --- |
    | ``course_end`` | the rider reaches the end of the course | terminated |
    | ``stalled`` | speed < 0.5 m/s on a climb for more than 5 s | terminated |
    | ``time_limit`` | ``max_episode_steps`` control steps (default 6000 = 600 s) | truncated |

    The step that ends an episode has ``info["episode_stats"]``
    (``velogym.EPISODE_STAT_KEYS``: return, cadence errors, shifts, failure flags, ...).

    With ``infos="lean"`` a step that does not end the episode returns an
    empty info (``action_mask`` only, with a dwell on); the step that ends it
    returns what ``"full"`` (the default) does, and ``env.unwrapped.info()``
    builds the last info when asked. Episodes are the same bit for bit.

    ## Arguments

    | argument | default | meaning |
    | --- | --- | --- |
    | ``version`` | 1 (``-v2``: 2) | the task version whose defaults apply to what is not given |
    | ``action_mode`` | ``"native"`` | ``"native"``, ``"box"`` or ``"multi_discrete"`` (SB3 needs box or multi_discrete for Ride) |
    | ``normalize`` | False | observations as ``(x - center) / scale`` (table above) |
    | ``lookahead_m`` | v1 (), v2 (10, 30, 60, 120) | distances ahead (m) at which the grade is observed |
    | ``observe_shift_history`` | v1 False, v2 True | observe the time since the last shift and its direction |
    | ``observe_error_integral`` | False | observe ``cadence_error_integral_rpm_s``, the cadence error summed over the episode's steps within ±10 rpm (rpm·s, clipped at ±300): a PID's integral term as an observation |
    | ``observe_fine_error`` | False | observe ``cadence_error_fine = tanh(error / 2 rpm)``, in [-1, 1]: the first rpm of error stands out after scaling by the spread |
    | ``observe_power_error`` | False | observe ``power_error = (P_rider - P_target) / P_target``, in [-1, 3]: a power meter; the force fraction alone hides the rider's weight |
    | ``min_shift_interval_s`` | 0 | minimum dwell between shifts (s, 0-60; tasks with shifts) |
    | ``max_force_change`` | 0.1 | the force change of action 1 (the thesis's fuzzy controllers use 1.0) |
    | ``force_levels`` | 21 | MultiDiscrete force levels over [-max, max] |
    | ``reward``, ``episode``, ``stats``, ``randomization``, ``rider_model``, ``drivetrain``, ``sim`` | core defaults | dicts overriding the core's config sections (see README) |
    | ``max_episode_steps`` | 6000 | truncation inside the core, and the horizon of the course-end credit |
    | ``infos`` | ``"full"`` | ``"full"``: every step's info; ``"lean"``: only at an episode's end (above) |
    | ``render_mode`` | None | ``"ansi"`` (a status line) or ``"rgb_array"`` (a side view) |

    ``gym.make(id, max_episode_steps=N)`` only adds Gymnasium's TimeLimit
    wrapper, which the env cannot see: to change the horizon of the
    episode statistics and the course-end credit too, pass
    ``episode={"max_episode_steps": N}``, which wins over a top-level
    ``max_episode_steps`` (``gym.make_vec`` passes its own, the registered
    6000, to the core).

    Box actions outside their bounds are clipped; NaN or infinite actions,
    discrete values outside the space, values that are not real numbers
    (bool, complex, object or string dtypes) and a wrong shape raise
    ValueError (any memory layout is read correctly; a single number may
    stand for a one-element action of a single env, but a ``(1, 1)`` array
    is not a ``(1,)`` action). Seeds are ints (or numpy integers) in
    ``[0, 2**64)``; non-JSON values (NaN, infinities, complex numbers) in
    ``options`` or the dict arguments raise :class:`velogym.EnvError` (a
    ValueError) naming the field; numpy scalars count as their numbers.

    ## Version History

    * v3: the cadence quality ``exp(-e / 10 rpm)``, never flat, and Ride's
      power share multiplied by it: v2 paid pedalling at the target power
      where the cadence was lost anyway (a fast descent). Else as v2.
    * v2: costs in step-rewards that price bursts, gear hunting (reversals
      within 2 s) and dithering; the shift history and a grade look-ahead at
      10-120 m observed; an optional dwell with action masks; ``info["cost"]``,
      ``"shift_blocked"``, ``"target_feasible"``; fitted RK4 at 0.02 s.
    * v1: reward of quality in [0, 1] per step with a course-end credit
      (stalling never pays); cadence-error observation; normalization by
      typical scales; ``max_force_change`` 0.1; Shift charges no force cost;
      Cadence gear and course grades chosen so the target is reachable;
      episode statistics in the final info; horizon 6000 steps in the core.
    * v0: initial release (negative per-step costs, a 100-point stall
      penalty: an agent could score better by stalling early).
"""


def core_spaces(core: Any) -> tuple[list[str], spaces.Box, spaces.Space]:
    """(observation names, observation Box, action space) of one env of a
    ``_core.Env`` or ``_core.Batch``, from the core's layouts."""
    names, _, low, high = core.observation_layout()
    action_mode = json.loads(core.config_json)["action_mode"]
    action_space = _space_from_layout(core.action_layout(), action_mode)
    return list(names), spaces.Box(low, high, dtype=np.float32), action_space


def _space_from_layout(
    components: Sequence[tuple[str, str, float, float, int]], action_mode: str
) -> spaces.Space:
    """Gymnasium action space of the core's action components."""
    kinds = {c[0] for c in components}
    if kinds == {"continuous"}:
        low = np.array([c[2] for c in components], dtype=np.float32)
        high = np.array([c[3] for c in components], dtype=np.float32)
        return spaces.Box(low, high, dtype=np.float32)
    if action_mode == "multi_discrete":
        return spaces.MultiDiscrete([c[4] for c in components])
    if kinds == {"discrete"} and len(components) == 1:
        return spaces.Discrete(components[0][4])
    return spaces.Dict(
        {
            c[1]: spaces.Box(np.float32(c[2]), np.float32(c[3]), shape=(1,), dtype=np.float32)
            if c[0] == "continuous"
            else spaces.Discrete(c[4])
            for c in components
        }
    )


def check_seed(seed: Any, name: str = "seed", count: int = 1) -> int:
    """``seed`` as a Python int in [0, 2**64 - count] (``count`` envs get
    ``seed``, ``seed + 1``, ...): an int or numpy integer; a float, a bool or
    anything else raises :class:`velogym.EnvError` (a ValueError)."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise _core.EnvError(
            f"{name} = {short_repr(seed)} must be an integer (an int or numpy integer), "
            f"not {type(seed).__name__}"
        )
    value = int(seed)
    top = 2**64 - count
    if not 0 <= value <= top:
        bound = "2**64 - 1" if count == 1 else f"2**64 - {count}"
        why = "" if count == 1 else f" (sub-envs get {name} + 0 .. {name} + {count - 1})"
        raise _core.EnvError(f"{name} = {value} is outside the allowed range [0, {bound}]{why}")
    return value


#: The info modes of the envs and vector envs: every step's info, or only an episode end's.
INFO_MODES = ("full", "lean")


def check_infos(value: Any) -> bool:
    """Whether info mode ``value`` (:data:`INFO_MODES`) is lean; else :class:`velogym.EnvError`."""
    if not isinstance(value, str) or value not in INFO_MODES:
        raise _core.EnvError(f"infos = {short_repr(value)} is not one of 'full', 'lean'")
    return value == "lean"


def check_count(value: Any, name: str) -> int:
    """``value`` as a Python int (an int or numpy integer, not a bool or a
    float), or :class:`velogym.EnvError`; the core checks the range."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise _core.EnvError(f"{name} = {short_repr(value)} must be an integer")
    return int(value)


def _check_steps(value: Any) -> int:
    if isinstance(value, (float, np.floating)) and math.isfinite(value) and value == int(value):
        value = int(value)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise _core.EnvError(f"max_episode_steps = {short_repr(value)} must be an integer")
    return int(value)


def build_config(task: str, **kwargs: Any) -> str:
    """EnvConfig JSON for the core from constructor arguments (None = core
    default). A NaN, an infinity, a complex number or an object that is not
    JSON data anywhere in them raises :class:`velogym.EnvError` naming the
    argument and field (``reward.w_power = nan is not a finite number``);
    numpy scalars count as the numbers they hold."""
    config: dict[str, Any] = {"task": task}
    for key, value in kwargs.items():
        if value is None or key == "max_episode_steps":
            continue
        if key == "episode":
            if not isinstance(value, Mapping):
                raise _core.EnvError(f"episode must be a dict, got {type(value).__name__}")
            value = dict(value)
        config[key] = value
    steps = kwargs.get("max_episode_steps")
    if steps is not None:
        # ``episode={"max_episode_steps": N}`` is the more specific: it wins over the
        # top-level value, which ``gym.make_vec`` always passes (the registered 6000).
        config.setdefault("episode", {}).setdefault("max_episode_steps", _check_steps(steps))
    return dumps(config, "", _core.EnvError)


def options_json(options: Any, what: str = "options") -> str | None:
    """Reset options as JSON for the core (None for none), or
    :class:`velogym.EnvError` naming the bad field."""
    if options is None:
        return None
    if not isinstance(options, Mapping):
        raise _core.EnvError(f"{what} must be a dict, got {type(options).__name__}")
    return dumps(options, what, _core.EnvError) if options else None


class VelogymEnv(gym.Env):
    """Base class of the three tasks; see :class:`RideEnv` for the full docs."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": RENDER_MODES, "render_fps": 10}
    task: ClassVar[str] = "ride"

    def __init__(
        self,
        *,
        version: int = 1,
        action_mode: str = "native",
        normalize: bool = False,
        lookahead_m: Sequence[float] | None = None,
        observe_shift_history: bool | None = None,
        observe_error_integral: bool | None = None,
        observe_fine_error: bool | None = None,
        observe_power_error: bool | None = None,
        min_shift_interval_s: float | None = None,
        max_force_change: float | None = None,
        force_levels: int | None = None,
        reward: Mapping[str, Any] | None = None,
        episode: Mapping[str, Any] | None = None,
        stats: Mapping[str, Any] | None = None,
        randomization: Mapping[str, Any] | None = None,
        rider_model: Mapping[str, Any] | None = None,
        drivetrain: Mapping[str, Any] | None = None,
        sim: Mapping[str, Any] | None = None,
        max_episode_steps: int | None = None,
        infos: str = "full",
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode = {render_mode!r} is not one of {RENDER_MODES} or None")
        self.render_mode = render_mode
        self._lean = check_infos(infos)
        config = build_config(
            self.task, version=version, action_mode=action_mode, normalize=normalize,
            lookahead_m=lookahead_m, observe_shift_history=observe_shift_history,
            observe_error_integral=observe_error_integral, observe_fine_error=observe_fine_error,
            observe_power_error=observe_power_error, min_shift_interval_s=min_shift_interval_s,
            max_force_change=max_force_change, force_levels=force_levels, reward=reward,
            episode=episode, stats=stats, randomization=randomization, rider_model=rider_model,
            drivetrain=drivetrain, sim=sim, max_episode_steps=max_episode_steps,
        )  # fmt: skip
        self._core = _core.Env(config)
        self.observation_names, self.observation_space, self.action_space = core_spaces(self._core)
        # The shape of an action the core reads as it is (flatten_action's fast path, inlined
        # in step): a one-dimensional Box or MultiDiscrete; None for the other spaces.
        shape = self.action_space.shape
        self._flat_shape = shape if shape is not None and len(shape) == 1 else None
        self.observation_units = list(self._core.observation_layout()[1])
        self._masks_in_info = masks_in_info(self._core.config_json)
        self._started = False
        self._stream_started = False
        self._renderer = None

    @property
    def config_json(self) -> str:
        """The full core EnvConfig (JSON) this env was built from."""
        return self._core.config_json

    def scenario(self) -> dict[str, Any] | None:
        """The fixed values of the current episode (course seed, wind, rider...)."""
        text = self._core.scenario_json()
        return None if text is None else json.loads(text)

    def episode_stats(self) -> dict[str, Any] | None:
        """The statistics of the current episode so far, or of the one that
        just ended (keys ``velogym.EPISODE_STAT_KEYS`` and ``end_reason``)."""
        stats = self._core.episode_stats()
        return None if stats is None else stats_dict(*stats)

    def replay_options(self) -> dict[str, Any] | None:
        """Reset options fixing every part of the current episode: a reset
        with them and the episode's seed replays it bit-identically."""
        text = self._core.replay_options_json()
        return None if text is None else json.loads(text)

    def info(self) -> dict[str, Any] | None:
        """The last step's (or reset's) full info, built now, without
        ``episode_stats`` and ``action_mask``; None before the first reset."""
        return self._core.info()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            seed = check_seed(seed)
        options_text = options_json(options)
        super().reset(seed=seed)
        if seed is None and not self._stream_started:
            # Never seeded: start the Rust stream from Gymnasium's entropy-seeded generator.
            seed = int(self.np_random.integers(0, 2**63))
        self._stream_started = True
        obs, info = self._core.reset(seed, options_text)
        if self._masks_in_info:
            info["action_mask"] = self._core.action_mask()
        self._started = True
        return obs, info

    def action_masks(self) -> np.ndarray:
        """The next step's allowed actions, int8 (1 = allowed), as
        sb3-contrib's ``MaskablePPO`` reads them: each discrete component's
        choices in order (Shift: 5; Ride ``multi_discrete``: the force levels,
        then the 5 shifts). Inside the minimum dwell
        (``min_shift_interval_s``) only "no shift" is allowed. A task without
        shifts or a ``box`` action mode raises :class:`velogym.EnvError`."""
        if not self._started:
            raise ResetNeeded("call reset() before action_masks()")
        return self._core.action_mask()

    def step(self, action):
        if (
            type(action) is np.ndarray
            and action.shape == self._flat_shape
            and (action.dtype is F32 or action.dtype is F64)
        ):
            flat = action
        else:
            flat = flatten_action(self.action_space, action)
        try:
            if self._lean:
                obs, reward, terminated, truncated = self._core.step_lean(flat)
                info = self._core.info() if terminated or truncated else {}
            else:
                obs, reward, terminated, truncated, info = self._core.step(flat)
        except _core.ResetNeeded as err:
            raise ResetNeeded(str(err)) from err
        if terminated or truncated:
            info["episode_stats"] = self.episode_stats()
        elif self._masks_in_info:
            info["action_mask"] = self._core.action_mask()
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode (choose 'ansi' or 'rgb_array')")
            return None
        if not self._started:
            raise ResetNeeded("call reset() before render()")
        info = self._core.info()
        if self.render_mode == "ansi":
            return status_line(info, self.scenario() or {})
        from velogym.sim.render import SideView

        if self._renderer is None:
            self._renderer = SideView()
        return self._renderer.draw(self._core, info)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


def masks_in_info(config_json: str) -> bool:
    """Whether infos carry ``action_mask``: with a minimum dwell on (a task
    with shifts and a discrete shift, as the core validates)."""
    config = json.loads(config_json)
    return config["min_shift_interval_s"] > 0 and config["action_mode"] != "box"


def stats_dict(values: Sequence[float], end_reason: str | None) -> dict[str, Any]:
    """One episode's statistics from the core's values and end reason."""
    stats: dict[str, Any] = dict(zip(_core.EPISODE_STAT_KEYS, map(float, values), strict=True))
    stats["end_reason"] = end_reason or ""
    return stats


def status_line(info: Mapping[str, Any], scenario: Mapping[str, Any]) -> str:
    """One text line: time, distance, speed, cadence against its target, gear,
    force, grade, and power against its target."""
    return (
        f"t={info['time_s']:7.1f}s d={info['distance_m']:8.1f}m v={info['speed_mps']:5.2f}m/s "
        f"cadence={info['cadence_rpm']:6.1f}/{scenario.get('target_cadence_rpm', 0.0):5.1f}rpm "
        f"gear={info['gear']} force={info['force_fraction']:.2f} grade={100 * info['grade']:+5.1f}% "
        f"power={info['rider_power_w']:6.1f}/{scenario.get('target_power_w', 0.0):5.1f}W"
        + (f" [{info['end_reason']}]" if info.get("end_reason") else "")
    )


class CadenceEnv(VelogymEnv):
    """Hold a target cadence with the pedal force in a fixed gear (thesis 3.2).

    ## Action space

    | mode | space | meaning |
    | --- | --- | --- |
    | native, box | ``Box(-1, 1, (1,))`` | force-fraction change x ``max_force_change``, added and saturated to [0, 1] |
    | multi_discrete | ``MultiDiscrete([21])`` | level k: change ``linspace(-max, max, 21)[k]`` |
    """

    __doc__ = (__doc__ or "") + _COMMON_DOC
    task = "cadence"


class ShiftEnv(VelogymEnv):
    """Hold a target cadence by shifting while a rider model pedals (thesis 3.3).

    The rider model (``rider_model``) is by default a rider holding the
    target power with a force cap (``{"kind": "target_power",
    "max_force_fraction": 1.0}``); ``{"kind": "fuzzy_force"}`` uses the
    thesis's fuzzy force controller instead.

    ## Action space

    | mode | space | meaning |
    | --- | --- | --- |
    | native | ``Discrete(5)`` | shift index - 2 gears (-2..+2), saturated to 1..8 |
    | multi_discrete | ``MultiDiscrete([5])`` | the same |
    | box | ``Box(-1, 1, (1,))`` | shift round(2 a) gears |
    """

    __doc__ = (__doc__ or "") + _COMMON_DOC
    task = "shift"


class RideEnv(VelogymEnv):
    """Pedal and shift together to hold a target cadence at a target power (thesis 5.3).

    ## Action space

    | mode | space | meaning |
    | --- | --- | --- |
    | native | ``Dict(force_change=Box(-1, 1, (1,)), shift=Discrete(5))`` | force change, shift index - 2 |
    | box | ``Box(-1, 1, (2,))`` | force change, shift round(2 a) |
    | multi_discrete | ``MultiDiscrete([21, 5])`` | force level, shift index |

    Stable-Baselines3 takes neither Dict nor Tuple actions: use
    ``action_mode="multi_discrete"`` (a shift that cannot saturate) or
    ``"box"`` (whose ``round(2 a)`` shift saturates at +-2 when a Gaussian
    policy's mean leaves [-1, 1]) with it.
    """

    __doc__ = (__doc__ or "") + _COMMON_DOC
    task = "ride"
