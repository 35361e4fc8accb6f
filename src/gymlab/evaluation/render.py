"""A video (GIF or MP4) of one greedy episode of a trained run, from the environments' own frames."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

from gymlab.configs import algorithms
from gymlab.errors import ExperimentError, first_line
from gymlab.store import files as _io

FORMATS = (".gif", ".mp4")
DEFAULT_FPS = {"CartPole": 50, "Acrobot": 15}  # the Gymnasium classes' render_fps
RENDER_EXTRA = 'pip install "gymlab[render]"'
# imageio-ffmpeg's writer, told the container (the atomic write's temporary name has no .mp4 for ffmpeg to
# read it from); blocks of 2 px, which H.264's yuv420p needs, so 600x400 frames keep their size
MP4_OPTIONS = {"plugin": "FFMPEG", "output_params": ["-f", "mp4"], "macro_block_size": 2}


def check_render_extra(suffix: str) -> None:
    """ExperimentError unless pygame and imageio (and, for MP4, an ffmpeg backend) are importable."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on stdout
    try:
        import imageio  # noqa: F401
        import pygame  # noqa: F401
    except ImportError as e:
        raise ExperimentError(f"rendering needs the render extra ({e.name} is missing): {RENDER_EXTRA}") from None
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ExperimentError("writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                                  "or use .gif") from None


def render(path: str | Path, out_file: str | Path, run: int = 0, seed: int = 0, fps: int | None = None) -> int:
    """Write one greedy episode of `run` to `out_file` (.gif or .mp4); the number of frames."""
    out_file = Path(out_file)
    suffix = out_file.suffix.lower()
    if suffix not in FORMATS:
        raise ExperimentError(f"--out must end in .gif or .mp4, got {out_file.name!r}")
    check_render_extra(suffix)
    import imageio.v3 as iio

    from gymlab.envs.rendering import render_frame
    from gymlab.evaluation.evaluate import check_run, load_policy, rollout_states

    policy = trainer, params, config = load_policy(path)
    env_id = config["env"]
    if algorithms.is_host_loop(trainer):  # gymnasium:<id>: the Gymnasium env's own rgb_array frames
        from gymlab.evaluation import host_eval

        check_run(run, params)
        frames = host_eval.frames(trainer, params[run], run, seed)
        env_id = env_id.removeprefix("gymnasium:")
    else:
        env_id, states = rollout_states(path, run, seed, policy)
        frames = [render_frame(env_id, s) for s in states]
    fps = fps or next((v for k, v in DEFAULT_FPS.items() if env_id.startswith(k)), 30)
    options = {"duration": 1000 / fps, "loop": 0} if suffix == ".gif" else MP4_OPTIONS | {"fps": fps}
    out_file.parent.mkdir(parents=True, exist_ok=True)
    try:
        with warnings.catch_warnings():  # JAX warns of any fork; the ffmpeg subprocess execs at once
            warnings.filterwarnings("ignore", r"os\.fork\(\) was called", RuntimeWarning)
            _io.write_atomic(out_file, lambda tmp: iio.imwrite(tmp, frames, extension=suffix, **options))
    except (OSError, ValueError, RuntimeError) as e:
        raise ExperimentError(f"cannot write {out_file}: {first_line(e)}") from None
    return len(frames)
