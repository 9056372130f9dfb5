"""Synthetic episodes and hand-made MCAP files for the log tests (no solver involved)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from wrapsim.logs import LogWriter
from wrapsim.logs.mcap_write import McapFileWriter
from wrapsim.logs.metadata import METADATA_NAME, encode_metadata
from wrapsim.logs.schemas import CHANNELS, schema_bytes

METADATA = {
    "surface": {"name": "ellipsoid", "n_vertices": 2562, "n_faces": 5120, "content_hash": "ab" * 32},
    "solver": {"tol": 1e-10, "max_iterations": 50, "fallback": True},
    "dt": 0.02,
    "motion": {"kind": "tangent", "speed": 0.1, "moving": "insertion"},
    "seed": 1234,
}


def make_state(rng: np.random.Generator, k: int, *, contact: bool = True, reference: bool = True) -> dict:
    """A valid /wrap/state record at step k with random (awkward) floats."""
    state = dict(
        t=0.02 * k, step=k,
        origin=rng.normal(size=3), insertion=rng.normal(size=3),
        entry=rng.normal(size=3) if contact else None, exit=rng.normal(size=3) if contact else None,
        length=float(rng.random() * 0.3), length_rate_fd=None if k == 0 else float(rng.normal() * 1e-3),
        length_rate_scholz=float(rng.normal()), length_ref=float(rng.random()) if reference else None,
        length_rate_ref=float(rng.normal()) if reference else None,
        iterations=int(rng.integers(0, 20)), residual=float(rng.random() * 1e-11),
        converged=bool(contact), status="converged" if contact else "no_contact",
    )
    if reference:
        state["reference_status"] = "converged"
    return state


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
        channels = {}
        for topic, (name, schema) in CHANNELS.items():
            channels[topic] = w.add_channel(topic, "json", w.add_schema(name, "jsonschema", schema_bytes(schema)))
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
    """A decoded-JSON state record (plain lists and floats), with fields changed or removed (value ...)."""
    rng = np.random.default_rng(seed + k)
    s = make_state(rng, k)
    out = {key: (v.tolist() if isinstance(v, np.ndarray) else v) for key, v in s.items()}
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
