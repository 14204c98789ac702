"""Engine statistics -> diagnostic_msgs/DiagnosticArray."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .stamps import make_header

# DiagnosticStatus levels as ints (the message stores them as one byte)
OK, WARN, ERROR, STALE = 0, 1, 2, 3

# keys of Simulation.statistics() shown by default, in this order
DEFAULT_KEYS = ("particles", "flame_particles", "gas_particles", "solid_particles",
                "ghost_particles", "dt_s", "dt_limit", "threads", "sim_time_s", "steps",
                "budget_hits", "flame_height_m", "max_temperature_k", "heat_release_w",
                "finite")


def _level_byte(level) -> bytes:
    if isinstance(level, (bytes, bytearray)):
        return bytes(level[:1])
    if int(level) not in (OK, WARN, ERROR, STALE):
        raise ValueError(f"diagnostics: level must be 0..3, got {level!r}")
    return bytes([int(level)])


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def diagnostics_from_statistics(stats: dict, stamp=0.0, name: str = "flame_sim: simulation",
                                hardware_id: str = "flame_sim", level: int | None = None,
                                message: str | None = None, extra: dict | None = None,
                                keys=DEFAULT_KEYS) -> DiagnosticArray:
    """One DiagnosticStatus of the statistics' `keys` (those present) then `extra` (e.g. the
    node's step time, real-time factor, pacing state). level defaults to ERROR when stats
    says the state is not finite, else OK."""
    values = [KeyValue(key=k, value=_text(stats[k])) for k in keys if k in stats]
    values += [KeyValue(key=str(k), value=_text(v)) for k, v in (extra or {}).items()]
    if level is None:
        level = OK if stats.get("finite", True) else ERROR
    if message is None:
        message = "running" if level == OK else "state is not finite"
    status = DiagnosticStatus(level=_level_byte(level), name=name, message=message,
                              hardware_id=hardware_id, values=values)
    return DiagnosticArray(header=make_header("", stamp), status=[status])


def diagnostics_to_dict(msg: DiagnosticArray) -> dict:
    """{status name: {key: value string, '_level': int, '_message': str}} (for tests, tools)."""
    out = {}
    for st in msg.status:
        d = {kv.key: kv.value for kv in st.values}
        d["_level"] = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
        d["_message"] = st.message
        out[st.name] = d
    return out
