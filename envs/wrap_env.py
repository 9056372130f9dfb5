"""``wrapsim/Wrap-v0``: one muscle cable wrapping one obstacle, stepped at a fixed dt."""

from __future__ import annotations

from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wrapsim import __version__
from wrapsim.analytic import Shape, twin
from wrapsim.checks import point as _point
from wrapsim.errors import InputError
from wrapsim.mesh import Surface, load_surface
from wrapsim.api import wrap
from wrapsim.wrap.cases import bounding_sphere, motion_direction, random_cases
from wrapsim.result import Status, WrapResult

MOTIONS = ("tangent", "normal", "bitangent")
MOVING = ("origin", "insertion", "both")
#: Index of each status in the observation's status flag.
STATUS_CODES = {status: code for code, status in enumerate(Status)}


class WrapEnv(gym.Env):
    """A cable from origin O to insertion I wrapping one bone or smooth shape.

    ## Description
    Each step moves the endpoints with a constant velocity for ``dt`` seconds
    (explicit Euler), then solves the wrapping path O -> P ~ Q -> I warm-started
    from the previous contact points (``wrapsim.wrap``), and reports its length,
    the finite-difference rate of the length, the analytic rate of Scholz et
    al. (2016) and, when the obstacle has an analytic twin, the reference
    solution on the smooth shape.  Used for continuity studies (scripted
    motions), MCAP log playback and controller prototyping.

    ## Action Space
    Endpoint velocities in m/s, ``Box(-max_speed, max_speed, (3,) or (6,), float32)``:
    the moving endpoint's velocity, or both (origin first) when ``moving="both"``.
    Actions are clipped to the box.  Ignored under a scripted ``motion``.
    Endpoints stay inside a workspace ball of four bounding radii around the
    obstacle (a step that would leave it stops at its edge).

    ## Observation Space
    ``Box(float32, (15,))``: origin (3), insertion (3), entry P (3), exit Q (3),
    length (m), analytic rate dL/dt (m/s), status flag (the index of the
    solver status in :class:`wrapsim.Status`: 0 converged, 1 no contact, ...).
    Without contact P and Q are both the midpoint of the straight segment.
    Every value is finite; after a failed solve the last valid path is shown.

    ## Rewards
    Tracking a target length profile: ``-|L - L*(t)| / L0`` per step, with
    L0 the length after reset and ``L*`` given by ``target_length`` (a
    number, a per-step sequence, or a function of time in seconds); by
    default ``L0 (1 + 0.05 sin(2 pi t))``, a 5 % oscillation at 1 Hz.

    ## Starting State
    The given ``origin`` and ``insertion`` (or ``options={"origin": ...,
    "insertion": ...}`` at reset); otherwise drawn from ``self.np_random``
    in a shell around the obstacle so that the segment crosses it
    (:func:`wrapsim.wrap.cases.random_cases`), redrawn until the cold solve
    converges.  Reset always solves cold (no warm start).

    ## Episode End
    Truncated after ``max_episode_steps`` steps (set through ``gymnasium.make``
    as well).  Terminated when the solver fails after its own fallbacks or an
    endpoint enters the obstacle; ``info["termination_reason"]`` says why.

    ## Arguments
    - ``surface``: a :class:`wrapsim.Surface`, an analytic shape, a built-in
      name (default ``"ellipsoid"``) or a mesh path.
    - ``origin``, ``insertion``: (3,) initial endpoints in metres, or None (random).
    - ``dt=0.02`` (s), ``max_episode_steps=50``.
    - ``motion``: None (agent control) or ``"tangent"``, ``"normal"``,
      ``"bitangent"`` (paper §2.4: along e_O, along -N_P, along B_P for the
      origin; the same at Q for the insertion), fixed at reset, at ``speed`` m/s.
    - ``moving``: ``"origin"``, ``"insertion"`` or ``"both"``.
    - ``log_dir``: None, or a folder for one MCAP log per episode.
    - ``reference``: ``"auto"`` (the analytic twin, ``surface.analytic``, when
      there is one), None, or a shape.
    - ``solver_options``: passed to :func:`wrapsim.wrap`.
    - ``max_speed=2.0`` (m/s per action component), ``target_length``,
      ``scene_every=10`` (log the scene path every k steps: 5 Hz), ``render_mode``.

    ## Version History
    - v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, surface: Any = "ellipsoid", origin: Sequence[float] | None = None,
                 insertion: Sequence[float] | None = None, *, dt: float = 0.02, max_episode_steps: int = 50,
                 motion: str | None = None, speed: float = 0.5, moving: str = "origin",
                 log_dir: str | None = None, reference: Any = "auto", solver_options: dict | None = None,
                 max_speed: float = 2.0, target_length: Any = None, scene_every: int = 10,
                 render_mode: str | None = None):
        self.source = str(surface) if not isinstance(surface, (Surface, Shape)) else getattr(surface, "source", None)
        self.obstacle = surface if isinstance(surface, (Surface, Shape)) else load_surface(surface)
        self.is_mesh = isinstance(self.obstacle, Surface)
        for name, value in (("dt", dt), ("speed", speed), ("max_speed", max_speed)):
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a positive finite number; got {value!r}")
        if isinstance(max_episode_steps, bool) or int(max_episode_steps) != max_episode_steps or max_episode_steps < 1:
            raise InputError(f"max_episode_steps must be a positive integer; got {max_episode_steps!r}")
        if motion is not None and motion not in MOTIONS:
            raise InputError(f"motion must be None or one of {MOTIONS}; got {motion!r}")
        if moving not in MOVING:
            raise InputError(f"moving must be one of {MOVING}; got {moving!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        if int(scene_every) != scene_every or scene_every < 1:
            raise InputError(f"scene_every must be a positive integer; got {scene_every!r}")
        self.dt, self.speed, self.max_speed = float(dt), float(speed), float(max_speed)
        self.max_episode_steps = int(max_episode_steps)
        self.motion, self.moving = motion, moving
        self.log_dir = log_dir
        self.solver_options = dict(solver_options or {})
        self.scene_every = int(scene_every)
        self.render_mode = render_mode
        self.target_length = target_length
        self.reference = self._reference(reference)
        self.origin0 = None if origin is None else _point("origin", origin)
        self.insertion0 = None if insertion is None else _point("insertion", insertion)

        centre, radius = self._bounds()
        self.workspace_centre, self.workspace_radius = centre, 4.0 * radius
        lo = centre - self.workspace_radius
        hi = centre + self.workspace_radius
        pos_lo, pos_hi = np.tile(lo, 4), np.tile(hi, 4)
        n_moving = 6 if moving == "both" else 3
        self.rate_bound = 2.0 * np.sqrt(3.0) * max(self.max_speed, self.speed)
        length_bound = 8.0 * self.workspace_radius
        self.observation_space = spaces.Box(
            low=np.concatenate([pos_lo, [0.0, -self.rate_bound, 0.0]]).astype(np.float32),
            high=np.concatenate([pos_hi, [length_bound, self.rate_bound, len(Status) - 1]]).astype(np.float32),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(-self.max_speed, self.max_speed, shape=(n_moving,), dtype=np.float32)
        self._writer = None
        self._figure = None
        self._result: WrapResult | None = None

    # -- set-up helpers -------------------------------------------------------------
    def _reference(self, reference):
        if reference == "auto":
            return twin(self.obstacle) if self.is_mesh else None
        if reference is None or isinstance(reference, Shape):
            return reference
        raise InputError(f"reference must be 'auto', None or an analytic shape; got {reference!r}")

    def _bounds(self) -> tuple[np.ndarray, float]:
        if self.is_mesh:
            return bounding_sphere(self.obstacle.vertices)
        return self.obstacle.bounding_sphere()

    def _target(self, t: float) -> float:
        L0, target = self._length0, self.target_length
        if target is None:
            return L0 * (1.0 + 0.05 * np.sin(2.0 * np.pi * t))
        if callable(target):
            return float(target(t))
        if np.ndim(target) == 0:
            return float(target)
        return float(target[min(self._step, len(target) - 1)])

    # -- Gymnasium API -----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        if self.spec is not None and self.spec.max_episode_steps is not None:
            self.max_episode_steps = int(self.spec.max_episode_steps)  # gymnasium.make(..., max_episode_steps=N)
        if "target_length" in options:
            self.target_length = options["target_length"]
        self._close_log()
        O = options.get("origin", self.origin0)
        I = options.get("insertion", self.insertion0)
        self._seed = seed
        if O is not None and I is not None:
            O, I = _point("origin", O), _point("insertion", I)
            result = wrap(self.obstacle, O, I, **self.solver_options)
            if not result.status.ok:
                raise InputError(f"the cold solve from origin {O.tolist()} and insertion {I.tolist()} ended "
                                 f"with status {result.status.value}; choose other endpoints")
        else:
            for _ in range(100):
                O, I = random_cases(self.obstacle, 1, self.np_random)[0]
                result = wrap(self.obstacle, O, I, **self.solver_options)
                if result.status is Status.CONVERGED:
                    break
            else:
                raise RuntimeError("no random start converged in 100 draws")
        self._O, self._I = O.copy(), I.copy()
        self._result = self._last_valid = result
        self._length0 = result.length
        self._prev_length = result.length
        self._t, self._step = 0.0, 0
        self._velocities = self._scripted_velocities(result)
        self._ref = self._solve_reference(None, result) if self.reference is not None else None
        # Under a scripted motion the velocity of the coming steps is known already.
        self._last_info = self._info(result, fd=None, v=self._velocities or (np.zeros(3), np.zeros(3)))
        if self.log_dir is not None:
            self._open_log()
            self._log(self._last_info, None)
        return self._observation(result, 0.0, result.status), dict(self._last_info)

    def step(self, action):
        if self._result is None:
            raise RuntimeError("call reset() before step()")
        if self._velocities is not None:
            v_o, v_i = self._velocities
        else:
            a = np.clip(np.asarray(action, dtype=np.float64), -self.max_speed, self.max_speed)
            if a.shape != self.action_space.shape or not np.all(np.isfinite(a)):
                raise InputError(f"action must be a finite array of shape {self.action_space.shape}; got {action!r}")
            zero = np.zeros(3)
            v_o, v_i = {"origin": (a, zero), "insertion": (zero, a), "both": (a[:3], a[3:])}[self.moving]
        O = self._clip(self._O + v_o * self.dt)
        I = self._clip(self._I + v_i * self.dt)
        self._step += 1
        self._t = self._step * self.dt
        terminated, reason = False, None
        try:
            result = wrap(self.obstacle, O, I, warm_start=self._result, **self.solver_options)
        except InputError as err:  # an endpoint entered the obstacle
            result, terminated, reason = self._last_valid, True, str(err)
        self._O, self._I = O, I
        if not terminated and not result.status.ok:
            terminated, reason = True, f"solver failed after its fallbacks: status {result.status.value}"
        shown = result if result.status.ok else self._last_valid
        if result.status.ok:
            self._last_valid = result
        self._result = shown
        fd = (shown.length - self._prev_length) / self.dt
        self._prev_length = shown.length
        if self.reference is not None and not terminated:
            self._ref = self._solve_reference(self._ref, shown)
        info = self._info(result, fd=fd, v=(v_o, v_i), shown=shown)
        if terminated:
            info["termination_reason"] = reason
        self._last_info = info
        truncated = self._step >= self.max_episode_steps
        if self._writer is not None:
            self._log(info, (v_o, v_i))
            if terminated or truncated:
                self._close_log()
        reward = -abs(shown.length - self._target(self._t)) / self._length0
        return (self._observation(shown, info["length_rate_scholz"], result.status), float(reward), terminated,
                truncated, info)

    # -- pieces of a step -------------------------------------------------------------
    def _scripted_velocities(self, result: WrapResult):
        if self.motion is None:
            return None
        zero = np.zeros(3)
        v_o = self.speed * motion_direction(result, self.motion, "origin") if self.moving != "insertion" else zero
        v_i = self.speed * motion_direction(result, self.motion, "insertion") if self.moving != "origin" else zero
        return v_o, v_i

    def _clip(self, x: np.ndarray) -> np.ndarray:
        d = x - self.workspace_centre
        r = float(np.linalg.norm(d))
        limit = 0.999 * self.workspace_radius
        return x if r <= limit else self.workspace_centre + d * (limit / r)

    def _solve_reference(self, previous: WrapResult | None, mesh_result: WrapResult) -> WrapResult | None:
        """The analytic twin's solution, warm-started; its side hinted by the mesh path."""
        hint = None
        if previous is None or not previous.in_contact:
            if mesh_result.in_contact:
                mid = 0.5 * (mesh_result.entry.xyz + mesh_result.exit.xyz)
                hint = mid + 0.5 * (mesh_result.entry.normal + mesh_result.exit.normal)
        try:
            ref = wrap(self.reference, self._O, self._I, warm_start=previous, hint=hint)
        except InputError:
            return None
        return ref if ref.status.ok else None

    def _info(self, result: WrapResult, *, fd, v, shown: WrapResult | None = None) -> dict:
        shown = shown or result
        v_o, v_i = v
        ref = self._ref
        d = result.diagnostics
        info = {
            "t": self._t,
            "step": self._step,
            "status": result.status.value,
            "converged": result.converged,
            "iterations": result.iterations,
            "residual": float(np.linalg.norm(result.residual)),
            "length": shown.length,
            "geodesic_length": shown.geodesic_length,
            "length_rate_fd": fd,
            "length_rate_scholz": shown.rate(v_o, v_i),
            "length_ref": None if ref is None else ref.length,
            "length_rate_ref": None if ref is None else ref.rate(v_o, v_i),
            "reference_status": None if ref is None else ref.status.value,
            "fallbacks": list(d.get("fallbacks", [])),
            "marching_iterations": d.get("marching_iterations"),
            "v_origin": v_o.copy(),
            "v_insertion": v_i.copy(),
        }
        return info

    def _observation(self, result: WrapResult, rate: float, status: Status) -> np.ndarray:
        """Observation of the path ``result`` (the last valid one after a failure), flagged with
        the status of this step's solve."""
        if result.in_contact:
            P, Q = result.entry.xyz, result.exit.xyz
        else:
            P = Q = 0.5 * (result.origin + result.insertion)
        flag = STATUS_CODES[status]
        obs = np.concatenate([self._O, self._I, P, Q, [result.length, np.clip(rate, -self.rate_bound, self.rate_bound),
                                                      flag]])
        obs = np.clip(obs, self.observation_space.low, self.observation_space.high).astype(np.float32)
        if not np.all(np.isfinite(obs)):  # never expected: every input above is finite
            raise FloatingPointError(f"non-finite observation {obs}")
        return obs

    # -- logs ---------------------------------------------------------------------------
    def _metadata(self) -> dict:
        ob = self.obstacle
        if self.is_mesh:
            surface = {"name": ob.name, "source": self.source, "n_vertices": ob.n_vertices, "n_faces": ob.n_faces,
                       "content_hash": ob.content_hash, "analytic": repr(ob.analytic)}
        else:
            surface = {"name": type(ob).__name__, "shape": repr(ob)}
        return {
            "surface": surface,
            "solver": {"kind": "mesh" if self.is_mesh else "analytic", **self.solver_options},
            "dt": self.dt,
            "motion": {"kind": self.motion, "speed": self.speed, "moving": self.moving,
                       "max_speed": self.max_speed},
            "seed": self._seed,
            "environment": {"id": "wrapsim/Wrap-v0", "max_episode_steps": self.max_episode_steps,
                            "origin": self._O.tolist(), "insertion": self._I.tolist(),
                            "reference": repr(self.reference), "scene_every": self.scene_every,
                            "solver_options": self.solver_options, "wrapsim_version": __version__},
        }

    def _open_log(self) -> None:
        from wrapsim.logs import LogWriter, episode_path

        stem = f"{getattr(self.obstacle, 'name', type(self.obstacle).__name__)}-{self.motion or 'agent'}"
        self._writer = LogWriter(episode_path(self.log_dir, stem), self._metadata())

    def _log(self, info: dict, velocities) -> None:
        r = self._result
        state = {
            "t": self._t, "step": self._step, "origin": self._O, "insertion": self._I,
            "entry": r.entry.xyz if r.in_contact else None, "exit": r.exit.xyz if r.in_contact else None,
            "length": info["length"], "length_rate_fd": info["length_rate_fd"],
            "length_rate_scholz": info["length_rate_scholz"], "length_ref": info["length_ref"],
            "length_rate_ref": info["length_rate_ref"], "iterations": info["iterations"],
            "residual": info["residual"], "converged": info["converged"], "status": info["status"],
            "reference_status": info["reference_status"], "fallbacks": info["fallbacks"],
        }
        scene = self._step % self.scene_every == 0
        kwargs = {}
        if velocities is not None:
            kwargs = {"v_origin": velocities[0], "v_insertion": velocities[1]}
        self._writer.write_step(
            state,
            path_points=r.path_points(self.obstacle, 10) if scene else None,
            mesh=self.obstacle if (self._step == 0 and self.is_mesh) else None,
            **kwargs,
        )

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
        from wrapsim.analysis.render import render_scene

        self._figure, image = render_scene(self._figure, self.obstacle, self._result)
        return image

    def close(self) -> None:
        self._close_log()
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure["figure"])
            self._figure = None

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_writer"] = None  # an open log belongs to this process; a copy starts without one
        state["_figure"] = None
        return state

