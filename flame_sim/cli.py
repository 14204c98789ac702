"""`flame-sim`: the headless front end (run, replay, recover, bench).

`run` needs no ROS graph. Recording sinks (MCAP, Rerun, PNG) live in `flame_sim.io.recording`
and are imported only when asked for, so a plain run loads numpy and numba only.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time

from .engine.config import DEFAULT_SCENE, SceneError, load_overrides, load_scene
from .engine.model import MODELS, ParameterError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="flame-sim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate a scene headless and print its statistics")
    run.add_argument("--scene", default=DEFAULT_SCENE,
                     help="a shipped scene name (candle, burner, merge, passing_plate, wind) or "
                          "a scene YAML path")
    run.add_argument("--config", help="YAML of parameter overrides")
    run.add_argument("--model", choices=MODELS,
                     help="the flame model (default: the scene's, else 'physical'); with it the "
                          "scene's block for that model applies (the physical model: 1.5 mm, "
                          "the candle 1.45 mm)")
    run.add_argument("--duration", type=float, help="simulated seconds (default: the scene's)")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--max-particles", type=int)
    run.add_argument("--json", action="store_true",
                     help="print the final statistics as one JSON object on the last line")
    viewer = run.add_mutually_exclusive_group()
    viewer.add_argument("--rerun", metavar="FILE.rrd", help="write a Rerun recording")
    viewer.add_argument("--rerun-spawn", action="store_true", help="stream to a new viewer")
    viewer.add_argument("--rerun-connect", metavar="URL", help="stream to a running viewer")
    run.add_argument("--mcap", metavar="FILE.mcap", help="record the ROS 2 topics to MCAP")
    run.add_argument("--no-sensors", action="store_true",
                     help="leave the thermal camera, colour camera and probe topics out of "
                          "--mcap and --rerun")
    run.add_argument("--render", metavar="FILE.png", help="render the last frame (paper 5.5)")
    run.add_argument("--animation", metavar="FILE.gif",
                     help="with --render: also write an animation of the run")
    replay = sub.add_parser("replay", help="republish an MCAP recording or convert it to Rerun")
    replay.add_argument("file")
    replay.add_argument("--rate", type=float, default=1.0)
    replay.add_argument("--loop", action="store_true")
    replay.add_argument("--delay", type=float, default=0.0, metavar="SECONDS",
                        help="wait this long after subscribers are found, before the first "
                             "message (as ros2 bag play --delay)")
    rviewer = replay.add_mutually_exclusive_group()
    rviewer.add_argument("--rerun", metavar="FILE.rrd")
    rviewer.add_argument("--rerun-spawn", action="store_true")
    rviewer.add_argument("--rerun-connect", metavar="URL")
    recover = sub.add_parser("recover", help="rewrite the complete messages of a recording cut "
                             "short (kill -9, power loss) into a valid, indexed MCAP file")
    recover.add_argument("broken", metavar="BROKEN.mcap")
    recover.add_argument("fixed", metavar="FIXED.mcap")
    bench = sub.add_parser("bench", help="speed, accuracy, stability and economy studies")
    bench.add_argument("study", nargs="?", default="all")
    bench.add_argument("--out", default="bench/results")
    bench.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    return parser


class Progress:
    """A one-line progress bar on a terminal (stderr); silent otherwise."""

    def __init__(self, total: float, enabled: bool):
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self.last = 0.0

    def update(self, stats: dict):
        now = time.monotonic()
        if not self.enabled or now - self.last < 0.2:
            return
        self.last = now
        frac = min(1.0, stats["sim_time_s"] / self.total) if self.total else 1.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r[{bar:<30}] {stats['sim_time_s']:6.2f}/{self.total:.2f} s  "
                         f"{stats['particles']:6d} particles  {stats['flame_particles']:5d} flame"
                         f"  RTF {stats['real_time_factor']:5.2f}")
        sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")


def run_scene(args) -> dict:
    from .engine.simulation import Simulation
    from .io.recording import signals

    overrides = load_overrides(args.config)
    if args.model:
        overrides = {**overrides, "model": args.model}
    scene = load_scene(args.scene, overrides)
    duration = scene.duration_s if args.duration is None else args.duration
    if not duration >= 0:
        raise SceneError(f"--duration: must be >= 0, got {duration}")
    sim = Simulation(scene, seed=args.seed, max_particles=args.max_particles)
    # Ctrl-C or SIGTERM becomes SystemExit(128 + signal) between frames: the run stops there,
    # its recordings are closed and its statistics so far are still printed
    signals.install([])
    sinks = []
    if (args.rerun or args.rerun_spawn or args.rerun_connect or args.mcap or args.render
            or args.animation):
        from .io.recording import open_sinks
        sinks = open_sinks(args, sim)
    t0 = time.perf_counter()
    sim.step()  # compiles (or loads the numba cache): start-up, not the simulation loop
    first_step_s = time.perf_counter() - t0
    sim.loop_wall_s = 0.0
    frame = 1.0 / scene.frame_rate_hz
    progress = Progress(duration, enabled=True)
    record_s = 0.0
    interrupted = None
    try:
        for sink in sinks:
            sink.on_frame(sim)
        while sim.time < duration - 1e-12:
            sim.advance(min(frame, duration - sim.time))
            t_rec = time.perf_counter()
            for sink in sinks:
                sink.on_frame(sim)
            record_s += time.perf_counter() - t_rec
            progress.update(sim.statistics())
    except (KeyboardInterrupt, SystemExit) as exc:
        code = exc.code if isinstance(exc, SystemExit) else 128 + signal.SIGINT
        interrupted = code if isinstance(code, int) else 1
    finally:
        progress.close()
        signals.begin_closing()
        for sink in sinks:
            sink.close()
    stats = sim.statistics()
    stats.update(scene=scene.name, first_step_s=first_step_s, recording_wall_s=record_s)
    for sink in sinks:
        stats.update(sink.summary())
    if interrupted is not None:
        for key, path in (("render_path", args.render), ("animation_path", args.animation)):
            if path:
                stats[key] = path
        stats["interrupted"] = _signal_name(interrupted - 128)
        stats["exit_code"] = interrupted
    return stats


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return str(signum)


def _interruption_note(stats: dict) -> str:
    """One line on stderr: where the run stopped and where its recordings are."""
    files = [str(stats[k]) for k in ("mcap_path", "rerun_target", "render_path",
                                     "animation_path") if stats.get(k)]
    where = f"; recordings closed: {', '.join(files)}" if files else ""
    return (f"flame-sim: interrupted by {stats['interrupted']} at t = "
            f"{stats['sim_time_s']:.3f} s of simulated time{where}")


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "run":
            stats = run_scene(args)
            if args.json:
                print(json.dumps(stats))
            else:
                for key, value in stats.items():
                    print(f"{key:>20}: {value}")
            if "interrupted" in stats:
                print(_interruption_note(stats), file=sys.stderr)
                return stats["exit_code"]
            return 0
        if args.command == "replay":
            from .io.replay import main as replay_main
            return replay_main(args)
        if args.command == "recover":
            from .io.recover import main as recover_main
            return recover_main(args)
        from .bench_cli import main as bench_main
        return bench_main(args)
    except (SceneError, ParameterError, ValueError) as exc:
        print(f"flame-sim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
