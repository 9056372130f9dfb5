"""``wrapsim/Wrap-v0``: one muscle cable wrapping one obstacle, stepped at a fixed dt.

This module imports wrapsim's subpackages, never the package root
(``import wrapsim`` registers the environment by a string entry point and
does not import this module).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wrapsim import checks, defaults
from wrapsim.analytic import Shape, twin
from wrapsim.api import wrap
from wrapsim.errors import InputError, WrapsimError
from wrapsim.logs.state import STATE_FIELD_NAMES, STATE_FIELDS, fill_value
from wrapsim.mesh import Surface, load_surface
from wrapsim.result import Status, WrapResult
from wrapsim.wrap.cases import bounding_sphere, random_cases
from wrapsim.wrap.motions import motion_direction

from . import ENV_ID
from .render import render_scene

MOTIONS = ("tangent", "normal", "bitangent")
MOVING = ("origin", "insertion", "both")
ACTION_FRAMES = ("world", "cable")
#: Index of each status in the observation's status flag.
STATUS_CODES = {status: code for code, status in enumerate(Status)}

#: The observation, one row per index range: (first index, size, meaning, unit).
OBSERVATION = (
    (0, 3, "origin O", "m"),
    (3, 3, "insertion I", "m"),
    (6, 3, "entry contact point P (midpoint of O-I without contact)", "m"),
    (9, 3, "exit contact point Q (midpoint of O-I without contact)", "m"),
    (12, 3, "unit direction e_O from O along the cable", "1"),
    (15, 3, "unit direction e_I along the cable into I", "1"),
    (18, 1, "length L / L0", "1"),
    (19, 1, "target length L*(t) / L0", "1"),
    (20, 1, "rate dL/dt over the last step (Scholz et al. 2016) / max_speed", "1"),
    (21, 1, "target rate dL*/dt / max_speed", "1"),
    (22, 1, "sin(2 pi t / target_period)", "1"),
    (23, 1, "cos(2 pi t / target_period)", "1"),
    (24, 1, "status flag: index of this step's wrapsim.Status", "1"),
    (25, 1, "stale flag: 1 when this step's solve failed and the last valid path is shown", "1"),
    (26, 1, "tracking error (L - L*) / L0", "1"),
)
OBS_SIZE = 27


def _coerce(field, value: Any) -> Any:
    """One ``info`` value in the convention of :mod:`wrapsim.logs.state` for its kind."""
    if value is None:
        if not (field.nullable or field.kind in ("str", "str_list")):
            raise InputError(f"state field {field.name} ({field.kind}) cannot be missing")
        return fill_value(field.kind)
    if field.kind == "float":
        return float(value)
    if field.kind == "int":
        return int(value)
    if field.kind == "bool":
        return bool(value)
    if field.kind == "str":
        return str(getattr(value, "value", value))
    if field.kind == "vec3":
        return np.array(value, dtype=np.float64).reshape(3)
    if field.kind == "str_list":
        return value if isinstance(value, str) else ",".join(str(getattr(v, "value", v)) for v in value)
    raise InputError(f"state field {field.name} has an unknown kind {field.kind!r}")


def state_info(values: dict) -> dict:
    """``info`` built from :data:`~wrapsim.logs.state.STATE_FIELDS`: exactly its keys, one type each.

    ``values`` maps every field name to its value or None (missing: the fill 0.0, zeros or "", never NaN,
    so that Gymnasium's ``==`` on infos holds; the ``has_*`` flags say what is missing).
    """
    if set(values) != set(STATE_FIELD_NAMES):
        extra, lost = sorted(set(values) - set(STATE_FIELD_NAMES)), sorted(set(STATE_FIELD_NAMES) - set(values))
        raise InputError(f"state values must have exactly the STATE_FIELDS keys; extra {extra}, missing {lost}")
    return {f.name: _coerce(f, values[f.name]) for f in STATE_FIELDS}


class _Target:
    """The tracking task's target length L*(t) and its rate (m, m/s)."""

    def __init__(self, target: Any, dt: float):
        self.dt = dt
        self.spec = target
        if target is None or callable(target):
            self.values = None
        elif np.ndim(target) == 0:
            self.values = np.array([checks.positive("target_length", target)])
        else:
            try:
                values = np.array(target, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise InputError(f"target_length must be a number, a sequence of numbers or a function of t; "
                                 f"got {target!r}") from exc
            if values.ndim != 1 or len(values) == 0 or not np.all(np.isfinite(values)) or np.any(values <= 0):
                raise InputError(f"target_length as a sequence must be a non-empty 1-D list of positive finite "
                                 f"lengths (m); got {target!r}")
            self.values = values

    def _at(self, t: float, L0: float) -> float:
        if self.spec is None:
            return L0 * (1.0 + defaults.ENV_TARGET_AMPLITUDE * math.sin(2.0 * math.pi * t / defaults.ENV_TARGET_PERIOD))
        value = self.spec(t)
        try:
            return checks.positive("target_length(t)", value)
        except InputError as err:
            raise InputError(f"target_length({t!r}) must return a positive finite length (m); got {value!r}") from err

    def __call__(self, step: int, t: float, L0: float) -> tuple[float, float]:
        """(L*, dL*/dt) at step ``step``, time ``t``."""
        if self.values is not None:
            v = self.values
            if step >= len(v) - 1:  # the last value is held
                return float(v[-1]), float((v[-1] - v[-2]) / self.dt) if step == len(v) - 1 and len(v) > 1 else 0.0
            hi, lo = step + 1, max(step - 1, 0)
            return float(v[step]), float((v[hi] - v[lo]) / ((hi - lo) * self.dt))
        h = 0.5 * self.dt
        return self._at(t, L0), (self._at(t + h, L0) - self._at(max(t - h, 0.0), L0)) / (t + h - max(t - h, 0.0))


class WrapEnv(gym.Env):
    """A cable from origin O to insertion I wrapping one bone or smooth shape.

    ## Description
    Each step moves the endpoints with a constant velocity for ``dt`` seconds
    (explicit Euler), then solves the wrapping path O -> P ~ Q -> I warm-started
    from the previous contact points (:func:`wrapsim.wrap`), and reports its
    length, the finite-difference rate of the length, the analytic rate of
    Scholz et al. (2016) and, when the obstacle has an analytic twin, the
    reference solution on it.  Used for continuity
    studies (scripted motions), MCAP log playback and as a learnable tracking
    task: move an endpoint so that the cable's length follows a target.

    ## Action Space
    ``Box(-1, 1, (3,) or (6,), float32)``: the moving endpoint's velocity in
    units of ``max_speed`` (m/s), or both (origin first) when ``moving="both"``,
    in the world frame (``action_frame="world"``, default) or in the cable's
    frame at that endpoint (``action_frame="cable"``).

    | index | meaning (world frame)                       | unit      | range   |
    |-------|---------------------------------------------|-----------|---------|
    | 0-2   | velocity of the moving endpoint (O, or I): x, y, z | max_speed | [-1, 1] |
    | 3-5   | velocity of I (only with ``moving="both"``): x, y, z | max_speed | [-1, 1] |

    | index | meaning (cable frame)                                         | unit      | range   |
    |-------|---------------------------------------------------------------|-----------|---------|
    | 0 (3) | along d, the direction that lengthens the cable: d = -e_O at O, +e_I at I, so dL/dt = max_speed a_0 | max_speed | [-1, 1] |
    | 1 (4) | along n1, a unit vector normal to d (d x the world axis least aligned with d, normalised) | max_speed | [-1, 1] |
    | 2 (5) | along n2 = d x n1                                             | max_speed | [-1, 1] |

    The cable frame is taken from the path shown before the step.  In it the
    rate of length change is one action component (to first order the
    others only swing the cable), so a policy linear in the observation can
    follow the target; in the world frame it must learn the product of e_O
    and the wanted rate (benchmarks/bench_rl.py measures both).

    Finite values outside [-1, 1] are clipped; NaN and +-inf raise
    :class:`wrapsim.InputError`.  Under a scripted ``motion`` the action is
    ignored: pass None (in a vector env ``[None] * num_envs``).  The
    endpoints stay in a workspace ball of four bounding radii around the
    obstacle: a step that would leave it stops at its edge, and the velocity
    reported in ``info`` is the one actually applied.

    ## Observation Space
    ``Box(float32, (27,))``; L0 is the length after reset; rates are in units of
    ``max_speed``, as actions are, so following the target's rate along e_O is
    the action ``-e_O dL*/dt / max_speed``.

    | index | meaning                                                     | unit | range |
    |-------|-------------------------------------------------------------|------|-------|
    | 0-2   | origin O                                                    | m    | workspace box |
    | 3-5   | insertion I                                                 | m    | workspace box |
    | 6-8   | entry contact point P (midpoint of O-I without contact)     | m    | workspace box |
    | 9-11  | exit contact point Q (midpoint of O-I without contact)      | m    | workspace box |
    | 12-14 | unit direction e_O from O along the cable                   | 1    | [-1, 1] |
    | 15-17 | unit direction e_I along the cable into I                   | 1    | [-1, 1] |
    | 18    | length L / L0                                               | 1    | [0, inf) |
    | 19    | target length L*(t) / L0                                    | 1    | (0, inf) |
    | 20    | rate dL/dt over the last step (Scholz, -e_O.v_O + e_I.v_I) / max_speed | 1 | (-inf, inf) |
    | 21    | target rate dL*/dt / max_speed                              | 1    | (-inf, inf) |
    | 22    | sin(2 pi t / target_period)                                 | 1    | [-1, 1] |
    | 23    | cos(2 pi t / target_period)                                 | 1    | [-1, 1] |
    | 24    | status flag: index of this step's :class:`wrapsim.Status` (0 converged, 1 no contact, 2 init failed, 3 Newton failed, 4 invalid path, 5 endpoint inside) | 1 | {0..5} |
    | 25    | stale flag: 1 when this step's solve failed and columns 6-21 show the last valid path | 1 | {0, 1} |
    | 26    | tracking error (L - L*(t)) / L0, the reward's argument      | 1    | (-inf, inf) |

    Every value is finite and nothing is clipped: a failed solve (its length
    is NaN, see :class:`wrapsim.WrapResult`) never reaches the observation or
    the reward; the last valid path is shown and flagged instead.

    ## Rewards
    ``-|L - L*(t)| / L0`` per step (dimensionless, at most 0), with L the
    length of the path shown (the last valid one after a failure) and ``L*``
    given by ``target_length``: a number, a per-step sequence (the last value
    held), or a function of time in seconds; by default
    ``L0 (1 + 0.05 sin(2 pi t / 1 s))``, a 5 % oscillation at 1 Hz.  The
    zero action scores about -0.032 per step on the default target.

    ## Starting State
    The given ``origin`` and ``insertion`` (or ``options={"origin": ...,
    "insertion": ...}`` at reset; both or neither); otherwise drawn from
    ``self.np_random`` in a shell of 1.2 to 3 bounding radii around the
    obstacle so that the segment crosses it
    (:func:`wrapsim.wrap.cases.random_cases`), redrawn until the cold solve
    converges.  Reset always solves cold (no warm start).  Refused with
    :class:`wrapsim.InputError`: an endpoint outside the workspace or inside
    the obstacle, coincident endpoints, only one of the two, a start whose
    cold solve fails, a target length that is not positive and finite.

    ## Episode End
    Truncation by Gymnasium's ``TimeLimit`` wrapper: registered with
    ``max_episode_steps=50`` (1 s), ``gymnasium.make(..., max_episode_steps=N)``
    sets another limit; a ``WrapEnv`` made directly never truncates.
    Terminated when an endpoint enters the obstacle (``info["status"]``
    ``"endpoint_inside"``, :attr:`wrapsim.Status.ENDPOINT_INSIDE`;
    ``info["failure"]`` says which endpoint) or the solver
    fails after its own fallbacks (``info["failure"]`` says how).  Stepping a
    terminated episode raises :class:`wrapsim.InputError` until ``reset()``.

    ## Info
    Exactly the fields of :data:`wrapsim.logs.state.STATE_FIELDS` on every
    step, reset included, one type each, so vector envs can stack them.
    Where a value does not exist its ``has_*`` flag (``has_length``,
    ``has_contact``, ``has_length_rate_fd``, ``has_reference``) is False and
    the value is the fill 0.0 (zeros for a point), never NaN: Gymnasium
    compares infos with ``==`` and NaN is unequal to itself.  Missing strings
    are ``""``; ``events`` and ``fallbacks`` are comma-separated strings.  The
    log writes ``null`` where a flag is False (``read_log`` gives NaN).

    ## Arguments
    - ``surface``: a :class:`wrapsim.Surface`, an analytic shape, a built-in
      name (default ``"ellipsoid"``) or a mesh path.
    - ``origin``, ``insertion``: (3,) initial endpoints in metres, or None (random).
    - ``dt=0.02`` (s).
    - ``motion``: None (agent control) or ``"tangent"``, ``"normal"``,
      ``"bitangent"`` (paper §2.4: along e_O, along -N_P, along B_P for the
      origin; the same at Q for the insertion), fixed at reset, at ``speed`` m/s.
    - ``moving``: ``"origin"``, ``"insertion"`` or ``"both"``.
    - ``log_dir``: None, or a folder for one MCAP log per episode.
    - ``reference``: ``"auto"`` (default: the analytic twin,
      ``surface.analytic``, when there is one; a smooth obstacle is its own
      reference, at no cost), None or a shape.  Solved every
      step, warm-started, at ``defaults.ENV_REFERENCE_GEODESIC_TOL``; None
      saves its cost (about 5 % of a warm step on the 2562-vertex ellipsoid,
      docs/results.md) when only the mesh path matters.
    - ``solver_options``: passed to :func:`wrapsim.wrap`.
    - ``action_frame``: ``"world"`` (default) or ``"cable"`` (see Action Space).
    - ``max_speed=2.0`` (m/s per action component), ``target_length``,
      ``target_period=1.0`` (s), ``scene_every=1`` (log the scene every k
      steps), ``render_mode`` (``"rgb_array"``: the obstacle, the cable on it,
      its contact points (blue) and endpoints (black), no plotting library needed).

    ## Version History
    - v0: first version.  Since then (same id, no published release): observation 26 (the tracking
      error), ``action_frame``, status 5 (``endpoint_inside``), missing ``info`` values 0.0 with a
      False ``has_*`` flag instead of NaN.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, surface: Any = "ellipsoid", origin: Sequence[float] | None = None,
                 insertion: Sequence[float] | None = None, *, dt: float = 0.02,
                 motion: str | None = None, speed: float = 0.5, moving: str = "origin",
                 log_dir: str | None = None, reference: Any = "auto", solver_options: dict | None = None,
                 max_speed: float = 2.0, target_length: Any = None, target_period: float | None = None,
                 scene_every: int = 1, render_mode: str | None = None, action_frame: str = "world"):
        self.source = str(surface) if not isinstance(surface, (Surface, Shape)) else getattr(surface, "source", None)
        self.obstacle = surface if isinstance(surface, (Surface, Shape)) else load_surface(surface)
        self.is_mesh = isinstance(self.obstacle, Surface)
        self.dt = checks.positive("dt", dt)
        self.speed = checks.positive("speed", speed)
        self.max_speed = checks.positive("max_speed", max_speed)
        self.target_period = checks.positive("target_period", defaults.ENV_TARGET_PERIOD if target_period is None
                                             else target_period)
        if motion is not None:
            checks.choice("motion", motion, (None, *MOTIONS))
        self.motion = motion
        self.moving = checks.choice("moving", moving, MOVING)
        self.action_frame = checks.choice("action_frame", action_frame, ACTION_FRAMES)
        if render_mode is not None:
            checks.choice("render_mode", render_mode, (None, *self.metadata["render_modes"]))
        self.render_mode = render_mode
        self.scene_every = checks.positive_int("scene_every", scene_every)
        if log_dir is not None:
            from wrapsim.logs.paths import log_folder  # lazy: only episodes that log load the log modules

            log_dir = log_folder(log_dir)
        self.log_dir = log_dir
        self.solver_options = dict(solver_options or {})
        self._target = _Target(target_length, self.dt)
        self.reference = self._reference(reference)
        if (origin is None) != (insertion is None):
            raise InputError(f"give both origin and insertion, or neither (a random start); "
                             f"got origin={origin!r}, insertion={insertion!r}")
        self.origin0 = None if origin is None else checks.point("origin", origin)
        self.insertion0 = None if insertion is None else checks.point("insertion", insertion)

        centre, radius = self._bounds()
        self.workspace_centre = centre
        self.workspace_radius = defaults.ENV_WORKSPACE_RADII * radius
        for name, x in (("origin", self.origin0), ("insertion", self.insertion0)):
            if x is not None:
                self._check_in_workspace(name, x)
        lo, hi = centre - self.workspace_radius, centre + self.workspace_radius
        inf = np.inf
        low = np.concatenate([np.tile(lo, 4), -np.ones(6), [0.0, 0.0, -inf, -inf, -1.0, -1.0, 0.0, 0.0, -inf]])
        high = np.concatenate([np.tile(hi, 4), np.ones(6), [inf, inf, inf, inf, 1.0, 1.0, len(Status) - 1, 1.0, inf]])
        self.observation_space = spaces.Box(low=low.astype(np.float32), high=high.astype(np.float32),
                                            dtype=np.float32)
        n_moving = 6 if moving == "both" else 3
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_moving,), dtype=np.float32)
        self._writer = None
        self._figure = None
        self._result: WrapResult | None = None
        self._terminated = False
        self._seed = None

    # -- set-up helpers -------------------------------------------------------------
    def _reference(self, reference):
        if isinstance(reference, str) and reference == "auto":
            # A smooth obstacle is its own reference: the solve is reused, not repeated.
            return twin(self.obstacle) if self.is_mesh else self.obstacle
        if reference is None or isinstance(reference, Shape):
            return reference
        raise InputError(f"reference must be 'auto', None or an analytic shape; got {reference!r}")

    def _bounds(self) -> tuple[np.ndarray, float]:
        if self.is_mesh:
            return bounding_sphere(self.obstacle.vertices)
        return self.obstacle.bounding_sphere()

    def _check_in_workspace(self, name: str, x: np.ndarray) -> None:
        r = float(np.linalg.norm(x - self.workspace_centre))
        if r > self.workspace_radius:
            raise InputError(f"{name} must lie in the workspace, the ball of radius {self.workspace_radius:.6g} m "
                             f"around {self.workspace_centre.tolist()}; got {x.tolist()} at {r:.6g} m")

    # -- Gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"origin", "insertion", "target_length"}
        if unknown:
            raise InputError(f"reset options must be among 'origin', 'insertion', 'target_length'; "
                             f"got {sorted(unknown)}")
        if "target_length" in options:
            self._target = _Target(options["target_length"], self.dt)
        self._close_log()
        O = options.get("origin", self.origin0)
        I = options.get("insertion", self.insertion0)
        if ("origin" in options) != ("insertion" in options):
            raise InputError("reset options must give both 'origin' and 'insertion', or neither")
        self._seed = seed
        if O is not None:
            O, I = checks.point("origin", O), checks.point("insertion", I)
            self._check_in_workspace("origin", O)
            self._check_in_workspace("insertion", I)
            if np.array_equal(O, I):
                raise InputError(f"origin and insertion must differ; got both {O.tolist()}")
            result = wrap(self.obstacle, O, I, **self.solver_options)
            if not result.status.ok:
                raise InputError(f"the cold solve from origin {O.tolist()} and insertion {I.tolist()} ended "
                                 f"with status {result.status.value} ({result.failure}); choose other endpoints")
        else:
            for _ in range(defaults.ENV_START_DRAWS):
                O, I = random_cases(self.obstacle, 1, self.np_random)[0]
                result = wrap(self.obstacle, O, I, **self.solver_options)
                if result.status is Status.CONVERGED:
                    break
            else:
                raise InputError(f"no random start converged in {defaults.ENV_START_DRAWS} draws with solver "
                                 f"options {self.solver_options}; last status {result.status.value}")
        self._O, self._I = O.copy(), I.copy()
        self._result = self._shown = result
        self._length0 = result.length
        self._prev_length = result.length
        self._t, self._step = 0.0, 0
        self._terminated = False
        self._velocities = self._scripted_velocities(result)
        self._ref = self._solve_reference(None, result) if self.reference is not None else None
        zero = np.zeros(3)
        info = self._info(result, fd=None, v=(zero, zero))
        self._check_target(info)
        if self.log_dir is not None:
            self._open_log()
            self._log(info, None)
        return self._observation(result, info), info

    def step(self, action):
        if self._result is None:
            raise InputError("call reset() before step()")
        if self._terminated:
            raise InputError("the episode has terminated (an endpoint entered the obstacle or the solver failed); "
                             "call reset() before stepping again")
        if self._velocities is not None:
            v_o, v_i = self._velocities
        else:
            v_o, v_i = self._action_velocities(action)
        O, v_o = self._move(self._O, v_o)
        I, v_i = self._move(self._I, v_i)
        self._step += 1
        self._t = self._step * self.dt
        self._O, self._I = O, I
        try:
            result = wrap(self.obstacle, O, I, warm_start=self._result, **self.solver_options)
        except InputError as err:  # the solver refuses endpoints inside (or on) the obstacle, or equal ones
            result = self._refused(O, I, err)
        terminated = not result.status.ok
        previous = self._shown
        if result.status.ok:
            self._shown = result
        self._result = self._shown
        self._terminated = terminated
        if self.reference is not None and not terminated:
            self._ref = self._solve_reference(self._ref, result)
        elif terminated:
            self._ref = None
        info = self._info(result, fd=(result.length - self._prev_length) / self.dt, v=(v_o, v_i), previous=previous)
        self._check_target(info)
        self._prev_length = result.length
        if self._writer is not None:
            self._log(info, (v_o, v_i))
            if terminated:
                self._close_log()
        reward = -abs(self._shown.length - info["target_length"]) / self._length0
        return self._observation(result, info), float(reward), terminated, False, info

    # -- pieces of a step -------------------------------------------------------------
    def _action_velocities(self, action) -> tuple[np.ndarray, np.ndarray]:
        a = action_array(action, self.action_space.shape) * self.max_speed
        zero = np.zeros(3)
        v_o, v_i = {"origin": (a, zero), "insertion": (zero, a), "both": (a[:3], a[3:])}[self.moving]
        if self.action_frame == "cable":
            e_o, e_i = self._shown.directions
            v_o, v_i = cable_frame(-e_o) @ v_o, cable_frame(e_i) @ v_i
        return v_o, v_i

    def _refused(self, O: np.ndarray, I: np.ndarray, err: InputError) -> WrapResult:
        """The failed result of a step whose endpoints the solver refused: ENDPOINT_INSIDE, naming the
        endpoint(s) inside, or INVALID_PATH when they coincide."""
        if np.array_equal(O, I):
            return WrapResult(O, I, Status.INVALID_PATH, (), math.nan, np.zeros(0), 0, False,
                              failure=f"origin and insertion coincide at {O.tolist()}: {err}")
        inside = [name for name, x in (("origin", O), ("insertion", I)) if self._inside(x)] or ["an endpoint"]
        return WrapResult(O, I, Status.ENDPOINT_INSIDE, (), math.nan, np.zeros(0), 0, False,
                          failure=f"{' and '.join(inside)} entered the obstacle: {err}")

    def _inside(self, x: np.ndarray) -> bool:
        """True when ``x`` is inside or on the obstacle (the solver's own test decides; this one names it)."""
        if self.is_mesh:
            return self.obstacle.signed_distance(x) <= defaults.ON_SURFACE_RTOL * self.obstacle.mean_edge_length
        return float(self.obstacle.value(x)) <= 0.0

    def _scripted_velocities(self, result: WrapResult):
        if self.motion is None:
            return None
        zero = np.zeros(3)
        v_o = self.speed * motion_direction(result, self.motion, "origin") if self.moving != "insertion" else zero
        v_i = self.speed * motion_direction(result, self.motion, "insertion") if self.moving != "origin" else zero
        return v_o, v_i

    def _move(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The endpoint after one Euler step at velocity ``v``, and the velocity applied: ``v``, or
        what stops it at the workspace's edge."""
        y = x + v * self.dt
        d = y - self.workspace_centre
        r = float(np.linalg.norm(d))
        limit = defaults.ENV_WORKSPACE_MARGIN * self.workspace_radius
        if r <= limit:
            return y, v
        y = self.workspace_centre + d * (limit / r)
        return y, (y - x) / self.dt

    def _solve_reference(self, previous: WrapResult | None, mesh_result: WrapResult) -> WrapResult | None:
        """The analytic twin's solution, warm-started; its side hinted by the mesh path."""
        if self.reference is self.obstacle:
            return mesh_result
        hint = None
        if previous is None or not previous.in_contact:
            if mesh_result.in_contact:
                mid = 0.5 * (mesh_result.entry.xyz + mesh_result.exit.xyz)
                hint = mid + 0.5 * (mesh_result.entry.normal + mesh_result.exit.normal)
        try:
            return wrap(self.reference, self._O, self._I, warm_start=previous, hint=hint,
                        geodesic_tol=defaults.ENV_REFERENCE_GEODESIC_TOL)
        except InputError:  # an endpoint inside the twin but outside the mesh
            return None

    def _info(self, result: WrapResult, *, fd: float | None, v, previous: WrapResult | None = None) -> dict:
        v_o, v_i = v
        events = _events(previous, result)
        ref = self._ref
        has_ref = ref is not None and ref.status.ok
        has_fd = fd is not None and math.isfinite(fd)
        target, target_rate = self._target(self._step, self._t, self._length0)
        d = result.diagnostics
        ok = result.status.ok
        info = state_info({
            "t": self._t, "step": self._step, "origin": self._O, "insertion": self._I,
            "v_origin": v_o, "v_insertion": v_i,
            "status": result.status, "converged": result.converged, "failure": result.failure,
            "has_length": ok, "events": events, "contacts": len(result.segments),
            "has_contact": result.in_contact,
            "entry": result.entry.xyz if result.in_contact else None,
            "exit": result.exit.xyz if result.in_contact else None,
            "length": result.length if ok else None, "geodesic_length": result.geodesic_length if ok else None,
            "length_rate_fd": fd if has_fd else None, "has_length_rate_fd": has_fd,
            "length_rate_scholz": result.rate(v_o, v_i) if ok else None,
            "length_ref": ref.length if has_ref else None,
            "length_rate_ref": ref.rate(v_o, v_i) if has_ref else None,
            "reference_status": "" if ref is None else ref.status,
            "has_reference": has_ref,
            "target_length": target, "target_rate": target_rate,
            "iterations": result.iterations,
            "marching_iterations": d.get("marching_iterations") or 0,
            "residual": float(np.linalg.norm(result.residual)) if len(result.residual) else 0.0,
            "fallbacks": tuple(d.get("fallbacks", ())),
        })
        return info

    def _check_target(self, info: dict) -> None:
        if not (math.isfinite(info["target_length"]) and info["target_length"] > 0
                and math.isfinite(info["target_rate"])):
            raise InputError(f"target_length must give a positive finite length with a finite rate; got "
                             f"{info['target_length']!r} m, {info['target_rate']!r} m/s at t = {self._t} s")

    def _observation(self, result: WrapResult, info: dict) -> np.ndarray:
        """Observation of the path shown (the last valid one after a failure), flagged with this step's status."""
        shown = self._shown
        if shown.in_contact:
            P, Q = shown.entry.xyz, shown.exit.xyz
        else:
            P = Q = 0.5 * (shown.origin + shown.insertion)
        e_o, e_i = shown.directions
        v_o, v_i = info["v_origin"], info["v_insertion"]
        L0 = self._length0
        phase = 2.0 * math.pi * self._t / self.target_period
        stale = 0.0 if result.status.ok else 1.0
        obs = np.concatenate([
            self._O, self._I, P, Q, e_o, e_i,
            [shown.length / L0, info["target_length"] / L0, shown.rate(v_o, v_i) / self.max_speed,
             info["target_rate"] / self.max_speed,
             math.sin(phase), math.cos(phase), STATUS_CODES[result.status], stale,
             (shown.length - info["target_length"]) / L0],
        ]).astype(np.float32)
        if not np.all(np.isfinite(obs)):  # never expected: every input above is finite
            raise WrapsimError(f"non-finite observation {obs.tolist()}")
        return obs

    # -- logs ---------------------------------------------------------------------------
    def _metadata(self) -> dict:
        ob = self.obstacle
        if self.is_mesh:
            surface = {"name": ob.name, "source": self.source, "n_vertices": ob.n_vertices, "n_faces": ob.n_faces,
                       "content_hash": ob.content_hash, "analytic": repr(ob.analytic)}
        else:
            # The shape as plain values: replay makes it again (wrapsim.analytic.shape_from_description).
            surface = {"name": type(ob).__name__, "shape": repr(ob), "description": ob.description}
        return {
            "surface": surface,
            "solver": {"kind": "mesh" if self.is_mesh else "analytic", **self.solver_options},
            "dt": self.dt,
            "motion": {"kind": self.motion, "speed": self.speed, "moving": self.moving,
                       "max_speed": self.max_speed, "action_frame": self.action_frame},
            "seed": self._seed,
            "environment": {"id": ENV_ID, "origin": self._O.tolist(), "insertion": self._I.tolist(),
                            "reference": repr(self.reference), "scene_every": self.scene_every,
                            "solver_options": self.solver_options},
        }

    def _open_log(self) -> None:
        from wrapsim.logs import LogWriter, episode_path  # lazy: only episodes that log load MCAP and the schemas

        stem = f"{getattr(self.obstacle, 'name', type(self.obstacle).__name__)}-{self.motion or 'agent'}"
        # The mesh (or shape) the cable wraps; the analytic twin is not drawn over it.
        self._writer = LogWriter(episode_path(self.log_dir, stem), self._metadata(), obstacles=[self.obstacle])

    def _log(self, info: dict, velocities) -> None:
        kwargs = {}
        if velocities is not None:
            kwargs = {"v_origin": velocities[0], "v_insertion": velocities[1]}
        scene = self._step % self.scene_every == 0
        points = self._shown.path_points(self.obstacle, 10) if scene else None
        self._writer.write_step(info, path_points=points, **kwargs)

    def _close_log(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    @property
    def log_path(self):
        """Path of the episode's MCAP log (None when not logging)."""
        return None if self._writer is None else self._writer.path

    # -- rendering and clean-up ----------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        self._figure, image = render_scene(self._figure, self.obstacle, self._shown)
        return image

    def close(self) -> None:
        self._close_log()
        self._figure = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_writer"] = None  # an open log belongs to this process; a copy starts without one
        state["_figure"] = None
        return state


def action_array(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """An agent's action as float64 of ``shape``, clipped to [-1, 1] (units of ``max_speed``).

    Raises
    ------
    InputError
        When it is not an array of that shape (None is only for a scripted motion) or not finite.
    """
    try:
        a = np.array(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"action must be an array of shape {shape}; got {action!r}") from exc
    if a.shape != shape:
        raise InputError(f"action must have shape {shape}; got {a.shape}"
                         + (" (None is only for a scripted motion)" if action is None else ""))
    if not np.all(np.isfinite(a)):
        raise InputError(f"action must be finite (in [-1, 1], units of max_speed); got {a.tolist()}")
    return np.clip(a, -1.0, 1.0)


def cable_frame(d: np.ndarray) -> np.ndarray:
    """(3, 3) matrix whose columns are d, n1, n2: the action's cable frame at an endpoint.

    ``d`` is the unit direction that lengthens the cable; n1 = d x the world axis least aligned
    with d (normalised), n2 = d x n1.  A zero ``d`` (coincident endpoints) gives the world frame.
    """
    if not np.any(d):
        return np.eye(3)
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(d)))] = 1.0
    n1 = np.cross(d, axis)
    n1 /= np.linalg.norm(n1)
    return np.column_stack([d, n1, np.cross(d, n1)])


def _events(previous: WrapResult | None, result: WrapResult) -> tuple[str, ...]:
    """The solver's topology events, plus those the contact counts show when the solver reports none.

    touch_down (no contact -> contact), lift_off (contact -> none), contact_added/removed (more or
    fewer segments); only between two valid paths.
    """
    events = [e.value for e in result.events]
    if previous is None or not (previous.status.ok and result.status.ok):
        return tuple(events)
    before, after = len(previous.segments), len(result.segments)
    derived = ("touch_down" if before == 0 and after > 0 else "lift_off" if before > 0 and after == 0
               else "contact_added" if after > before else "contact_removed" if after < before else None)
    if derived and derived not in events:
        events.append(derived)
    return tuple(events)
