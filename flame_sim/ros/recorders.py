"""The node's optional recorders: MCAP (what subscribers see) and a Rerun viewer or file.
Either failing disables itself with an error line; the live topics go on."""
from __future__ import annotations

import threading


class LockedRecorder:
    """Writes from the publisher thread and the diagnostics timer, one at a time; a failing
    recorder stops recording, never the node."""

    def __init__(self, recorder, logger):
        self._rec = recorder
        self._lock = threading.Lock()
        self._logger = logger
        self._failed = False

    def write(self, topic, msg, stamp_ns):
        with self._lock:
            if self._failed:
                return
            try:
                self._rec.write(topic, msg, int(stamp_ns))
            except Exception as exc:  # recording is optional; the live topics go on
                self._failed = True
                self._logger.error(f"mcap: writing {topic} failed, recording stops: {exc!r}")

    def close(self):
        with self._lock:
            self._rec.close()


def open_mcap(path, sim, frame_id, logger):
    if not path:
        return None
    try:
        from flame_sim.io.recording import SCENE_METADATA, McapRecorder, scene_metadata
        rec = McapRecorder(path, metadata={SCENE_METADATA: scene_metadata(sim, frame_id)})
        logger.info(f"recording to {path!r}")
        return LockedRecorder(rec, logger)
    except Exception as exc:  # ImportError or a bad path: live topics still work
        logger.error(f"mcap_path {path!r}: recording disabled: {exc!r}")
        return None


def open_rerun(target, logger):
    if not target:
        return None
    try:
        from flame_sim.io.recording import RerunSink
        return RerunSink.from_target(target)
    except Exception as exc:
        logger.error(f"rerun {target!r}: viewer disabled: {exc!r}")
        return None


class RerunFrames:
    """Calls the Rerun sink with each frame (engine held); a failure stops the viewer only."""

    def __init__(self, sink, logger):
        self.sink = sink
        self.logger = logger

    def __call__(self, sim):
        if self.sink is None:
            return
        try:
            self.sink.on_frame(sim)
        except Exception as exc:
            self.logger.error(f"rerun: logging failed, viewer stops: {exc!r}")
            self.sink = None
