"""``wrapsim/WrapMany-v0``: several cables over one obstacle, all stepped together.

The paper's motivation is many cables sharing one surface's precomputation
(238 muscle elements in a lumbar spine model).  This environment steps N
cables over one bone per ``step``: every cable's origin moves, every cable is
re-solved warm-started from its own previous path, and the observation,
reward and ``info`` hold one row per cable.

All cables are solved in one place, :meth:`WrapManyEnv._solve_all`: one
:func:`wrapsim.wrap_many` batch call (issue 10 item 2), warm-started from the
previous step's batch.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wrapsim import checks, defaults
from wrapsim.analytic import Shape
from wrapsim.api import wrap
from wrapsim.batch import BatchResult, obstacle_key, wrap_many
from wrapsim.errors import InputError
from wrapsim.mesh import Surface, load_surface
from wrapsim.result import Status, WrapResult
from wrapsim.wrap.cases import bounding_sphere, random_cases
from wrapsim.wrap.motions import motion_direction

from .wrap_env import MOTIONS, action_array, cable_frame

#: Per-cable observation row: (first index, size, meaning, unit).
OBSERVATION_ROW = (
    (0, 3, "origin O", "m"),
    (3, 3, "unit direction e_O from O along the cable", "1"),
    (6, 1, "length L / L0", "1"),
    (7, 1, "target length L*(t) / L0", "1"),
    (8, 1, "tracking error (L - L*) / L0", "1"),
    (9, 1, "target rate dL*/dt / max_speed", "1"),
)
ROW_SIZE = 10


class WrapManyEnv(gym.Env):
    """N cables from origins O_i to insertions I_i over one bone or smooth shape.

    ## Description
    Each step moves every cable's origin with a constant velocity for ``dt``
    seconds, then solves every cable warm-started from its own previous path
    (one :func:`wrapsim.wrap_many` batch call).  The task per cable is the
    single-cable env's tracking task: follow ``L0_i (1 + 0.05 sin 2 pi t)``.

    ## Action Space
    ``Box(-1, 1, (N, 3), float32)``: row i is cable i's origin velocity in
    units of ``max_speed``, in the cable frame (column 0 lengthens the cable:
    dL_i/dt = max_speed a_i0; columns 1-2 are normal to it, see
    :func:`wrapsim.envs.wrap_env.cable_frame`) or the world frame
    (``action_frame="world"``: x, y, z).  Finite values are clipped to
    [-1, 1]; NaN and +-inf raise :class:`wrapsim.InputError`.  Under a scripted
    ``motion`` pass None.

    ## Observation Space
    ``Box(float32, (N, 10))``, one row per cable (L0_i is cable i's length after reset):

    | column | meaning                                  | unit | range |
    |--------|------------------------------------------|------|-------|
    | 0-2    | origin O_i                               | m    | workspace box |
    | 3-5    | unit direction e_O of cable i            | 1    | [-1, 1] |
    | 6      | length L_i / L0_i                        | 1    | [0, inf) |
    | 7      | target length L*_i(t) / L0_i             | 1    | (0, inf) |
    | 8      | tracking error (L_i - L*_i) / L0_i       | 1    | (-inf, inf) |
    | 9      | target rate dL*_i/dt / max_speed         | 1    | (-inf, inf) |

    ## Rewards
    The mean over cables of ``-|L_i - L*_i(t)| / L0_i``.

    ## Starting State
    N random starts from ``self.np_random`` (as in ``wrapsim/Wrap-v0``), each
    redrawn until its cold solve converges, or ``options={"origins": (N, 3),
    "insertions": (N, 3)}`` at reset.

    ## Episode End
    Truncation by Gymnasium's ``TimeLimit`` (registered with
    ``max_episode_steps=50``).  Terminated when any cable's solve fails or an
    origin enters the obstacle (``info["statuses"]`` says which).  Stepping a
    terminated episode raises :class:`wrapsim.InputError` until ``reset()``.

    ## Info
    One (N,) array per key on every step, one dtype each: ``lengths`` (m, 0.0
    where ``has_length`` is False), ``has_length`` (bool), ``rates_scholz``
    (m/s, 0.0 where missing), ``contacts`` (int), ``target_lengths`` (m),
    ``target_rates`` (m/s); ``statuses``, the cables' :class:`wrapsim.Status`
    values comma-separated (a str: Gymnasium compares infos numerically);
    ``t`` and ``step``.

    ## Arguments
    - ``surface``: a :class:`wrapsim.Surface`, an analytic shape, a built-in name or a mesh path.
    - ``n_cables=8``; ``dt=0.02`` (s); ``max_speed=2.0`` (m/s); ``action_frame="cable"``.
    - ``motion``: None (agent control) or ``"tangent"``, ``"normal"``, ``"bitangent"`` at ``speed`` m/s.
    - ``solver_options``: passed to :func:`wrapsim.wrap`.

    ## Version History
    - v0: first version.
    """

    metadata = {"render_modes": [], "render_fps": 50}

    def __init__(self, surface: Any = "ellipsoid", n_cables: int = 8, *, dt: float = 0.02,
                 motion: str | None = None, speed: float = 0.5, max_speed: float = 2.0,
                 action_frame: str = "cable", solver_options: dict | None = None):
        self.obstacle = surface if isinstance(surface, (Surface, Shape)) else load_surface(surface)
        self.is_mesh = isinstance(self.obstacle, Surface)
        self.n_cables = checks.positive_int("n_cables", n_cables)
        self.dt = checks.positive("dt", dt)
        self.speed = checks.positive("speed", speed)
        self.max_speed = checks.positive("max_speed", max_speed)
        if motion is not None:
            checks.choice("motion", motion, (None, *MOTIONS))
        self.motion = motion
        self.action_frame = checks.choice("action_frame", action_frame, ("world", "cable"))
        self.solver_options = dict(solver_options or {})
        centre, radius = (bounding_sphere(self.obstacle.vertices) if self.is_mesh
                          else self.obstacle.bounding_sphere())
        self.workspace_centre, self.workspace_radius = centre, defaults.ENV_WORKSPACE_RADII * radius
        n = self.n_cables
        lo, hi = centre - self.workspace_radius, centre + self.workspace_radius
        inf = np.inf
        low = np.concatenate([lo, -np.ones(3), [0.0, 0.0, -inf, -inf]])
        high = np.concatenate([hi, np.ones(3), [inf, inf, inf, inf]])
        self.observation_space = spaces.Box(np.tile(low, (n, 1)).astype(np.float32),
                                            np.tile(high, (n, 1)).astype(np.float32), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n, 3), dtype=np.float32)
        self._results: list[WrapResult] | None = None
        self._terminated = False

    # -- the one place where the cables are solved -------------------------------------------------
    def _solve_all(self, origins: np.ndarray, insertions: np.ndarray,
                   warm: list[WrapResult] | None) -> list[WrapResult]:
        """Every cable's path, warm-started from ``warm`` (one result per cable) when given.

        One :func:`wrapsim.wrap_many` call: cable k equals ``wrapsim.wrap`` warm-started from
        ``warm[k]``.  The batch refuses an endpoint inside the obstacle for the whole batch; then
        the cables are solved one by one so that only the refused ones get a failed
        ENDPOINT_INSIDE result.
        """
        batch = None if warm is None else BatchResult(tuple(warm), obstacle_key(self.obstacle))
        try:
            return list(wrap_many(self.obstacle, origins, insertions, warm_start=batch, **self.solver_options))
        except InputError:
            pass
        out = []
        for k in range(len(origins)):
            try:
                out.append(wrap(self.obstacle, origins[k], insertions[k],
                                warm_start=None if warm is None else warm[k], **self.solver_options))
            except InputError as err:
                out.append(WrapResult(origins[k], insertions[k], Status.ENDPOINT_INSIDE, (), math.nan,
                                      np.zeros(0), 0, False, failure=f"cable {k}: {err}"))
        return out

    # -- Gymnasium API ------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"origins", "insertions"}
        if unknown:
            raise InputError(f"reset options must be among 'origins', 'insertions'; got {sorted(unknown)}")
        if ("origins" in options) != ("insertions" in options):
            raise InputError("reset options must give both 'origins' and 'insertions', or neither")
        n = self.n_cables
        if "origins" in options:
            O, I = (checks.points(name, options[name]) for name in ("origins", "insertions"))
            if O.shape != (n, 3) or I.shape != (n, 3):
                raise InputError(f"origins and insertions must have shape ({n}, 3); got {O.shape} and {I.shape}")
            results = self._solve_all(O, I, None)
            bad = [k for k, r in enumerate(results) if not r.status.ok]
            if bad:
                raise InputError(f"the cold solves of cables {bad} failed ({results[bad[0]].failure}); "
                                 f"choose other endpoints")
        else:
            results = []
            for _ in range(defaults.ENV_START_DRAWS):
                cases = random_cases(self.obstacle, n - len(results), self.np_random)
                O, I = np.array([c[0] for c in cases]), np.array([c[1] for c in cases])
                results += [r for r in self._solve_all(O, I, None) if r.status is Status.CONVERGED]
                if len(results) == n:
                    break
            else:
                raise InputError(f"fewer than {n} random starts converged in {defaults.ENV_START_DRAWS} rounds")
        self._results = results
        self._O = np.array([r.origin for r in results])
        self._I = np.array([r.insertion for r in results])
        self._L0 = np.array([r.length for r in results])
        self._t, self._step, self._terminated = 0.0, 0, False
        self._v = None
        self._scripted = None
        if self.motion is not None:
            self._scripted = np.array([self.speed * motion_direction(r, self.motion, "origin") for r in results])
        info = self._info(results)
        return self._observation(info), info

    def step(self, action):
        if self._results is None:
            raise InputError("call reset() before step()")
        if self._terminated:
            raise InputError("the episode has terminated (a cable's solve failed or an origin entered the "
                             "obstacle); call reset() before stepping again")
        v = self._scripted if self._scripted is not None else self._velocities(action)
        O = self._O + v * self.dt
        d = O - self.workspace_centre
        r = np.linalg.norm(d, axis=1, keepdims=True)
        limit = defaults.ENV_WORKSPACE_MARGIN * self.workspace_radius
        O = np.where(r > limit, self.workspace_centre + d * (limit / np.maximum(r, 1e-300)), O)
        v = (O - self._O) / self.dt
        results = self._solve_all(O, self._I, self._results)
        self._O, self._v = O, v
        self._step += 1
        self._t = self._step * self.dt
        ok = np.array([res.status.ok for res in results])
        # A failed cable keeps its last valid path in the observation; the episode ends.
        self._results = [new if good else old for new, old, good in zip(results, self._results, ok)]
        self._terminated = not ok.all()
        info = self._info(results)
        shown = np.array([res.length for res in self._results])
        reward = float(np.mean(-np.abs(shown - info["target_lengths"]) / self._L0))
        return self._observation(info), reward, self._terminated, False, info

    # -- pieces -------------------------------------------------------------------------------------
    def _velocities(self, action) -> np.ndarray:
        v = action_array(action, self.action_space.shape) * self.max_speed
        if self.action_frame == "cable":
            v = np.array([cable_frame(-res.directions[0]) @ vk for res, vk in zip(self._results, v)])
        return v

    def _targets(self) -> tuple[np.ndarray, np.ndarray]:
        w = 2.0 * math.pi / defaults.ENV_TARGET_PERIOD
        A = defaults.ENV_TARGET_AMPLITUDE
        return self._L0 * (1.0 + A * math.sin(w * self._t)), self._L0 * A * w * math.cos(w * self._t)

    def _info(self, results: list[WrapResult]) -> dict:
        ok = np.array([res.status.ok for res in results])
        v = self._v
        zero = np.zeros(3)
        target, target_rate = self._targets()
        return {
            "t": self._t, "step": self._step,
            "lengths": np.array([res.length if good else 0.0 for res, good in zip(results, ok)]),
            "has_length": ok,
            "rates_scholz": np.array([res.rate(zero if v is None else v[k], zero) if ok[k] else 0.0
                                      for k, res in enumerate(results)]),
            "contacts": np.array([len(res.segments) for res in results], dtype=np.int64),
            "target_lengths": target, "target_rates": target_rate,
            "statuses": ",".join(res.status.value for res in results),
        }

    def _observation(self, info: dict) -> np.ndarray:
        shown = self._results
        L = np.array([res.length for res in shown])
        e_o = np.array([res.directions[0] for res in shown])
        rows = np.column_stack([self._O, e_o, L / self._L0, info["target_lengths"] / self._L0,
                                (L - info["target_lengths"]) / self._L0, info["target_rates"] / self.max_speed])
        return rows.astype(np.float32)
