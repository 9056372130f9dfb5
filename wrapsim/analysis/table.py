"""The continuity table that ``wrapsim study`` prints, one row per episode."""

from __future__ import annotations


def _pct(x: float | None) -> str:
    return "   -  " if x is None else f"{100 * x:6.2f}"


def _num(x: float | None) -> str:
    return "    -    " if x is None else f"{x:9.2e}"


HEAD = ("motion     method   steps  fails |FD-Scholz| max  rms (% speed) |FD-ref| max  rms (% speed)"
        "  max jump (%)  |L-Lref| max (m)")


def format_table(rows) -> str:
    """The table of :class:`~wrapsim.analysis.study.StudyRow` rows (figures of :mod:`~wrapsim.analysis.continuity`)."""
    lines = [HEAD, "-" * len(HEAD)]
    for r in rows:
        f = r.figures
        lines.append(
            f"{r.motion:<10} {r.method:<8} {f.steps:5d} {r.failures:6d}   {_pct(f.fd_vs_scholz_max_rel)}  "
            f"{_pct(f.fd_vs_scholz_rms_rel)}            {_pct(f.fd_vs_ref_max_rel)}  {_pct(f.fd_vs_ref_rms_rel)}"
            f"          {_pct(f.max_rate_jump_rel)}      {_num(f.length_error_max)}"
        )
    return "\n".join(lines)
