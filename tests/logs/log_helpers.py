"""Synthetic episodes and hand-made MCAP files for the log tests (no solver involved)."""

from __future__ import annotations

import atexit
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis.configuration import set_hypothesis_home_dir

from wrapsim.logs import LogWriter
from wrapsim.logs.mcap_file import McapFileWriter
from wrapsim.logs.encode import state_message
from wrapsim.logs.metadata import METADATA_NAME, encode_metadata
from wrapsim.logs.schemas import CHANNELS, schema_bytes

# hypothesis keeps its cache in a temporary folder, not in the checkout (.hypothesis/); set on import, before the
# test modules' @given decorators run
_HYPOTHESIS_HOME = tempfile.mkdtemp(prefix="wrapsim-hypothesis-")
set_hypothesis_home_dir(_HYPOTHESIS_HOME)
atexit.register(shutil.rmtree, _HYPOTHESIS_HOME, True)

METADATA = {
    "surface": {"name": "ellipsoid", "n_vertices": 2562, "n_faces": 5120, "content_hash": "ab" * 32},
    "solver": {"tol": 1e-10, "max_iterations": 50, "fallback": True},
    "dt": 0.02,
    "motion": {"kind": "tangent", "speed": 0.1, "moving": "insertion"},
    "seed": 1234,
}


def make_state(rng: np.random.Generator, k: int, *, contact: bool = True, reference: bool = True) -> dict:
    """A valid state in ``info`` conventions at step k with random (awkward) floats; where a value is missing,
    the fill 0.0 (zeros) and its flag False."""
    zero3 = np.zeros(3)
    return dict(
        t=0.02 * k, step=k, origin=rng.normal(size=3), insertion=rng.normal(size=3),
        v_origin=rng.normal(size=3) if k else np.zeros(3), v_insertion=rng.normal(size=3) if k else np.zeros(3),
        status="converged" if contact else "no_contact", converged=bool(contact), failure="", has_length=True,
        events="touch_down" if k == 1 else ("lift_off,contact_added" if k == 2 else ""),
        contacts=1 if contact else 0, has_contact=contact,
        entry=rng.normal(size=3) if contact else zero3, exit=rng.normal(size=3) if contact else zero3,
        length=float(rng.random() * 0.3), geodesic_length=float(rng.random() * 0.1) if contact else 0.0,
        length_rate_fd=0.0 if k == 0 else float(rng.normal() * 1e-3), has_length_rate_fd=k > 0,
        length_rate_scholz=float(rng.normal()),
        length_ref=float(rng.random()) if reference else 0.0,
        length_rate_ref=float(rng.normal()) if reference else 0.0,
        reference_status="converged" if reference else "", has_reference=reference,
        target_length=float(rng.random()), target_rate=float(rng.normal()),
        iterations=int(rng.integers(0, 20)), marching_iterations=int(rng.integers(0, 3)),
        residual=float(rng.random() * 1e-11), fallbacks="marching" if k % 7 == 6 else "",
    )


def write_episode(path: Path, n_steps: int, seed: int = 0, **writer_options) -> tuple[list[dict], list[tuple]]:
    """Write a closed episode of n_steps steps after reset; returns the states and (t, v_o, v_i) actions."""
    rng = np.random.default_rng(seed)
    states, actions = [], []
    with LogWriter(path, METADATA, **writer_options) as log:
        for k in range(n_steps + 1):
            state = make_state(rng, k, contact=k % 4 != 3, reference=k % 5 != 2)
            path_points = rng.normal(size=(int(rng.integers(2, 40)), 3))
            if k == 0:
                log.write_step(state, path_points=path_points)
            else:
                vo, vi = rng.normal(size=3), rng.normal(size=3)
                log.write_step(state, v_origin=vo, v_insertion=vi, path_points=path_points)
                actions.append((state["t"], vo, vi))
            states.append(state)
    return states, actions


def craft(path: Path, messages: list[tuple[str, int, object]], *, metadata: dict | None = METADATA,
          message_count_delta: int = 0, close: bool = True) -> Path:
    """Write an MCAP file with wrapsim's channels and arbitrary messages, bypassing LogWriter's checks.

    messages: (topic, log_time_ns, payload) with payload a dict (JSON-encoded) or bytes (written as is).
    message_count_delta: added to the message count of the summary statistics (to forge a mismatch).
    """
    with open(path, "xb") as f:
        w = McapFileWriter(f, library="test", compression="")
        if metadata is not None:
            w.add_metadata(METADATA_NAME, encode_metadata({"wrapsim_version": "test", **metadata}))
        channels, schema_ids = {}, {}
        for topic, (name, schema) in CHANNELS.items():
            if name not in schema_ids:
                schema_ids[name] = w.add_schema(name, "jsonschema", schema_bytes(schema))
            channels[topic] = w.add_channel(topic, "json", schema_ids[name])
        sequence = {t: 0 for t in channels}
        for topic, t_ns, payload in messages:
            data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
            w.add_message(channels[topic], sequence[topic], t_ns, t_ns, data)
            sequence[topic] += 1
        w._message_count += message_count_delta
        if close:
            w.finish()
        else:
            w.flush()
    return path


def state_json(k: int, seed: int = 0, **changes) -> dict:
    """A decoded-JSON state message (null for missing), with fields changed or removed (value ...)."""
    rng = np.random.default_rng(seed + k)
    s = make_state(rng, k)
    out = state_message(s)
    for key, value in changes.items():
        if value is ...:
            out.pop(key)
        else:
            out[key] = value
    return out


def steps(seed: int, n: int):
    """n deterministic (state, v_origin, v_insertion, path_points) steps."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        yield make_state(rng, k), rng.normal(size=3), rng.normal(size=3), rng.normal(size=(8, 3))


def one_step_log(path: Path, metadata: dict, **writer_options) -> Path:
    """A closed log with the state after reset only."""
    with LogWriter(path, metadata, **writer_options) as log:
        log.write_step(make_state(np.random.default_rng(0), 0))
    return path
