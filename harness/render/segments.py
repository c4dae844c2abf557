"""The video's frames on every core: contiguous blocks rendered by worker processes, each to its
own H.264 segment, joined without re-encoding.

On 2 cores one renderer leaves a core idle for about half of each frame: its own thread builds
the scene and issues the draw calls (llvmpipe's vertex work runs there) while llvmpipe's
rasteriser threads wait, then they rasterise while it waits. ``render_segments`` splits the
frames into ``workers`` contiguous blocks; each worker is a fresh Python process
(``python -m harness.render.worker JOB J0 J1 SEGMENT``: not ``multiprocessing``, whose
``spawn`` re-imports the caller's main script, and whose ``fork`` would copy an EGL display the
parent may hold) with ``cores // workers`` rasteriser threads (``LP_NUM_THREADS``) and its own
ffmpeg, and writes its block to a segment in a temporary folder beside the video. The segments
are joined by ffmpeg's concat demuxer with ``-c copy`` (same encoder settings, each segment
opening on a key frame) and the joined file's frame count is checked against the frames asked
for. Frame j is the same whichever process renders it: the times and the camera poses are
computed once, by the caller, and handed to the workers in the pickled job.

Progress: each worker prints its frame count on its standard output, which the parent reads. A
worker's error is raised in the parent (its last line and the worker's block); an interrupt
stops the workers, and the temporary folder (job, segments) is removed whatever happens.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["available_cores", "render_segments"]

_ROOT = str(Path(__file__).resolve().parents[2])  # the folder holding the harness package


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def render_segments(
    job: dict[str, Any],
    path: Path,
    n: int,
    workers: int,
    progress: Callable[[float], None] | None = None,
) -> None:
    """Render frames 0..n-1 of ``job`` (``harness.render.video``'s) to the MP4 ``path`` with
    ``workers`` processes, each running ``video.render_block`` on its block."""
    import imageio_ffmpeg

    bounds = [round(k * n / workers) for k in range(workers + 1)]
    env = dict(os.environ, LP_NUM_THREADS=str(max(1, available_cores() // workers)))
    env["PYTHONPATH"] = os.pathsep.join([_ROOT, *filter(None, [env.get("PYTHONPATH")])])
    with tempfile.TemporaryDirectory(prefix=f".{path.name}.parts-", dir=path.parent) as parts:
        folder = Path(parts)
        job_file = folder / "job.pickle"
        job_file.write_bytes(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))
        segments = [folder / f"part{k:02d}.mp4" for k in range(workers)]
        logs = [folder / f"part{k:02d}.err" for k in range(workers)]  # a file: a pipe could fill
        counts = [0] * workers
        procs: list[subprocess.Popen] = []
        readers: list[threading.Thread] = []
        try:
            for k in range(workers):
                cmd = [sys.executable, "-m", "harness.render.worker", str(job_file),
                       str(bounds[k]), str(bounds[k + 1]), str(segments[k])]  # fmt: skip
                with open(logs[k], "w") as err:
                    procs.append(
                        subprocess.Popen(
                            cmd, env=env, stdout=subprocess.PIPE, stderr=err, text=True
                        )
                    )
                readers.append(threading.Thread(target=_count, args=(procs[k], counts, k)))
                readers[k].start()
            _wait(procs, readers, counts, n, progress)
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
                p.wait()
            for t in readers:
                t.join()
        # a worker's own failure (exit code > 0) before the ones stopped because of it (< 0)
        for k in sorted(range(workers), key=lambda k: procs[k].returncode < 0):
            if procs[k].returncode != 0:
                last = logs[k].read_text(errors="replace").strip().splitlines()[-1:]
                why = last[0] if last else f"exit code {procs[k].returncode}"
                raise RuntimeError(f"video frames {bounds[k]}-{bounds[k + 1] - 1}: {why}")
        _join(imageio_ffmpeg.get_ffmpeg_exe(), segments, folder / "list.txt", path)
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    if frames != n:
        raise RuntimeError(f"the joined video has {frames} frames, {n} were rendered")


def _count(proc: subprocess.Popen, counts: list[int], k: int) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.strip().isdigit():
            counts[k] = int(line)


def _wait(procs, readers, counts, n: int, progress) -> None:
    while any(t.is_alive() for t in readers):
        for t in readers:
            t.join(timeout=0.2)
            if progress is not None:
                progress(min(1.0, sum(counts) / n))
        if any(p.poll() not in (None, 0) for p in procs):
            return  # a worker failed: the caller stops the others and reports it


def _join(ffmpeg: str, segments: list[Path], listing: Path, out: Path) -> None:
    """Concatenate the segments into ``out`` without re-encoding."""
    listing.write_text("".join(f"file '{s.as_posix()}'\n" for s in segments))
    cmd = [ffmpeg, "-y", "-loglevel", "error", "-f", "concat", "-safe", "0", "-i", str(listing),
           "-c", "copy", "-f", "mp4", str(out)]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        msg = " ".join(done.stderr.split())[-300:]
        raise RuntimeError(f"ffmpeg could not join the video's segments: {msg}")
