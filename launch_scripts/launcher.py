"""`flame-sim-launch`: start a node set of launch_scripts/description.py without `ros2 launch`.

    flame-sim-launch passing_plate rerun:=spawn
    flame-sim-launch flame_sim scene:=burner publish_rate_hz:=15.0
    flame-sim-launch --list

Each node runs as a child process (`python -m <module> --ros-args ...`) in its own session, so a
terminal's Ctrl-C reaches the launcher once and the launcher forwards it: SIGINT and SIGTERM
are passed on to every child, and SIGHUP (the terminal was closed) is passed on as SIGTERM;
the children then get 10 s to exit before SIGTERM, then SIGKILL. A child also dies with the
launcher: it is started with a parent-death signal (Linux prctl PR_SET_PDEATHSIG = SIGTERM),
so a launcher killed with SIGKILL leaves no orphan publishing. When one child exits on its
own, the others are stopped too, and the exit status is the first non-zero status of a child
(0 when all exited cleanly).
"""
from __future__ import annotations

import argparse
import ctypes
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from .description import LAUNCHES, command_line, describe, resolve

GRACE_S = 10.0
PR_SET_PDEATHSIG = 1        # linux/prctl.h
# what each signal the launcher receives is passed on to its children as
FORWARDED = {signal.SIGINT: signal.SIGINT, signal.SIGTERM: signal.SIGTERM,
             signal.SIGHUP: signal.SIGTERM}


def die_with_parent(parent_pid: int):
    """A preexec_fn: SIGTERM to this child when its parent dies (the setting survives exec).
    If the parent is already gone (it died between fork and here), exit at once."""
    def arrange():
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # not Linux: the launcher's handlers still forward
            return
        if os.getppid() != parent_pid:
            os._exit(1)
    return arrange


def parse_assignments(items) -> dict:
    values = {}
    for item in items:
        if ":=" not in item:
            raise ValueError(f"expected name:=value, got {item!r}")
        name, value = item.split(":=", 1)
        values[name] = value
    return values


def child_env() -> dict:
    """The children import flame_sim, msg_adapters and launch_scripts like the launcher."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    return env


class Launcher:
    def __init__(self, launch: str, values: dict | None = None, python: str = sys.executable):
        self.spec = describe(launch)
        self.commands = [(node.name, command_line(node, params, python))
                         for node, params in resolve(self.spec, values)]
        self.procs = []
        self._stopping = False

    def start(self):
        env = child_env()
        for name, cmd in self.commands:
            print(f"[flame-sim-launch] {name}: {' '.join(cmd)}", flush=True)
            self.procs.append((name, subprocess.Popen(
                cmd, env=env, start_new_session=True, preexec_fn=die_with_parent(os.getpid()))))

    def signal_all(self, sig):
        for _, proc in self.procs:
            if proc.poll() is None:
                try:
                    proc.send_signal(sig)
                except ProcessLookupError:
                    pass

    def stop(self, sig=signal.SIGINT):
        self._stopping = True
        self.signal_all(sig)
        for escalate in (signal.SIGTERM, signal.SIGKILL):
            deadline = time.monotonic() + GRACE_S
            while time.monotonic() < deadline and any(p.poll() is None for _, p in self.procs):
                time.sleep(0.05)
            if all(p.poll() is not None for _, p in self.procs):
                break
            self.signal_all(escalate)
        for _, proc in self.procs:
            proc.wait()

    def wait(self) -> int:
        """Until a child exits (or a signal stops us); then stop the rest."""
        while not self._stopping:
            if any(p.poll() is not None for _, p in self.procs):
                for name, p in self.procs:
                    if p.poll() is not None:
                        print(f"[flame-sim-launch] {name} exited with {p.returncode}",
                              flush=True)
                self.stop(signal.SIGINT)
                break
            time.sleep(0.1)
        codes = [p.returncode for _, p in self.procs]
        return next((c for c in codes if c), 0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="flame-sim-launch", description=__doc__.split("\n")[0])
    parser.add_argument("launch", nargs="?", default="flame_sim", choices=sorted(LAUNCHES))
    parser.add_argument("arguments", nargs="*", metavar="name:=value")
    parser.add_argument("--list", action="store_true", help="show launches and arguments")
    parser.add_argument("--dry-run", action="store_true", help="print the commands only")
    args = parser.parse_intermixed_args(argv)
    if args.list:
        for spec in LAUNCHES.values():
            print(f"{spec.name}: {spec.description}")
            for a in spec.arguments:
                print(f"    {a.name}:={a.default}  {a.description}")
        return 0
    try:
        launcher = Launcher(args.launch, parse_assignments(args.arguments))
    except (KeyError, ValueError) as exc:
        print(f"flame-sim-launch: error: {exc.args[0]}", file=sys.stderr)
        return 2
    if args.dry_run:
        for name, cmd in launcher.commands:
            print(f"{name}: {' '.join(cmd)}")
        return 0

    def forward(signum, _frame):
        launcher._stopping = True
        launcher._signal = signum

    launcher._signal = None
    for sig in FORWARDED:
        signal.signal(sig, forward)
    launcher.start()
    code = launcher.wait()
    if launcher._signal is not None:
        launcher.stop(FORWARDED[launcher._signal])
        code = next((p.returncode for _, p in launcher.procs if p.returncode), 0)
    return code


if __name__ == "__main__":
    sys.exit(main())
