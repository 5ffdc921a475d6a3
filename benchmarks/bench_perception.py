"""Benchmark perception: perceive() on three 160 x 120 camera images.

Run from the repository root::

    .venv/bin/python benchmarks/bench_perception.py

Prints the median time of one ``perceive`` call on three fixture images
(cameras left, forward, right: panels as a renderer shows them, several of a
colour, touching colours, shading) and, measured in the same run on the same
three images, the median of ``cv2.cvtColor(image, cv2.COLOR_RGB2HSV)`` for
each of the three: the first step of perception and a floor it cannot go
under. The ratio of the two is what to compare across machines. Also prints
``segment`` + ``fill_bins`` for the three images, ``perceive_batch`` per pose,
and ``perceive`` on three noisy fixtures (salt specks everywhere make every
colour's crop the whole image: a worst case, not a rendered frame) and on
the three rendered poses of tests/fixtures/rendered/ (three frames each),
each beside the per-image, per-colour labelling that ``perceive`` replaced
(tests/perception_reference.py, "before") on the same images, and their
ratios to cvtColor x3.
Beside the wall-clock median: its 5th percentile and the median thread CPU
time, the better estimates of the unloaded cost on a shared machine.
``perceive`` is the compiled run-length labelling (perception/runs.py);
``perceive_opencv``, the OpenCV one-pass pipeline it replaced, is timed beside
it on every image set.
``table_rows()`` gives the row of the common benchmark table: ``perceive`` vs
``cv2.cvtColor`` x3 on the same images in the same run, target ratio 2.5
(docs/perception.md, Speed). Takes about 15 seconds.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from perception import DEFAULT_PARAMS, fill_bins, perceive, perceive_batch, segment  # noqa: E402
from perception.blobs import perceive_opencv  # noqa: E402

FIXTURES = ROOT / "tests" / "fixtures"
RENDERED = ("centre_north_east", "south_west_corner_looking_north", "near_east_wall")
TARGET = 2.5
"""Largest allowed ratio perceive / cvtColor x3 (the issue "Every stage at its limit", item 3)."""
CAMERAS = ("five_green", "touching", "shading")  # left, forward, right
NOISY = ("mixed", "salt", "too_many_red")
ROUNDS, CALLS = 10, 60


def load(name: str) -> np.ndarray:
    """A fixture PNG as (120, 160, 3) uint8 RGB."""
    bgr = cv2.imread(str(FIXTURES / f"{name}.png"), cv2.IMREAD_COLOR)
    if bgr is None:
        raise FileNotFoundError(f"missing fixture {name}.png; run tests/fixtures/make_fixtures.py")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def per_call_times(fns: dict[str, Callable[[], object]]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Wall-clock and thread CPU seconds per call of each function.

    Measured in interleaved rounds (round 1: every function, round 2: every
    function, ...), so that a change of machine load favours none of them.
    CPU time leaves out the time the thread waited for a core: on a shared
    machine it is the steadier of the two.
    """
    wall: dict[str, list[float]] = {name: [] for name in fns}
    cpu: dict[str, list[float]] = {name: [] for name in fns}
    for fn in fns.values():
        fn()  # warm up
    for _ in range(ROUNDS):
        for name, fn in fns.items():
            for _ in range(CALLS):
                start, start_cpu = time.perf_counter(), time.thread_time()
                fn()
                cpu[name].append(time.thread_time() - start_cpu)
                wall[name].append(time.perf_counter() - start)
    return {name: (np.array(wall[name]), np.array(cpu[name])) for name in fns}


def load_rendered(pose: str) -> np.ndarray:
    """The three rendered camera frames of one pose of tests/fixtures/rendered/, (3, 120, 160, 3)."""
    names = [f"{pose}_cam_{cam}" for cam in ("left", "forward", "right")]
    return np.stack([load(f"rendered/{name}") for name in names])


def reference_perceive() -> Callable[[np.ndarray], np.ndarray]:
    """The per-image, per-colour labelling perceive replaced (tests/perception_reference.py)."""
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        import perception_reference
    finally:
        sys.path.remove(str(ROOT / "tests"))
    return lambda images: perception_reference.perceive(images, DEFAULT_PARAMS)


def measure() -> tuple[dict[str, float], dict[str, float], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Median wall and CPU microseconds per call of each function, and the raw times."""
    images = np.stack([load(name) for name in CAMERAS])
    noisy = np.stack([load(name) for name in NOISY])
    rendered = {pose: load_rendered(pose) for pose in RENDERED}
    batch = np.stack([images, noisy, images[::-1], noisy[::-1]])  # 4 poses
    before = reference_perceive()
    fns: dict[str, Callable[[], object]] = {
        "perceive": lambda: perceive(images),
        "cvtColor x3": lambda: [cv2.cvtColor(image, cv2.COLOR_RGB2HSV) for image in images],
        "perceive before": lambda: before(images),
        "perceive_opencv": lambda: perceive_opencv(images),
        "segment+fill_bins x3": lambda: [fill_bins(segment(image)) for image in images],
        "perceive noisy": lambda: perceive(noisy),
        "before noisy": lambda: before(noisy),
        "opencv noisy": lambda: perceive_opencv(noisy),
        "perceive_batch": lambda: perceive_batch(batch),
    }
    for pose, frames in rendered.items():
        fns[f"perceive {pose}"] = lambda frames=frames: perceive(frames)
        fns[f"before {pose}"] = lambda frames=frames: before(frames)
        fns[f"opencv {pose}"] = lambda frames=frames: perceive_opencv(frames)
    times = per_call_times(fns)
    wall, cpu = times["perceive_batch"]
    times["perceive_batch"] = (wall / len(batch), cpu / len(batch))
    median = {name: float(np.median(w)) * 1e6 for name, (w, _) in times.items()}
    median_cpu = {name: float(np.median(c)) * 1e6 for name, (_, c) in times.items()}
    return median, median_cpu, times


def rows_from(median: dict[str, float]) -> list[dict]:
    """The common table's row from measured medians (us)."""
    return [
        {
            "stage": "perceive, 3 images 160 x 120",
            "ours_s": median["perceive"] * 1e-6,
            "limit_s": median["cvtColor x3"] * 1e-6,
            "limit": "cv2.cvtColor RGB2HSV of the three images alone (3 calls), same images, same run",
            "target": TARGET,
        },
        {
            "stage": "perceive_opencv (the OpenCV one-pass pipeline perceive replaced), same 3 images",
            "ours_s": median["perceive_opencv"] * 1e-6,
            "limit_s": median["cvtColor x3"] * 1e-6,
            "limit": "cv2.cvtColor RGB2HSV of the three images alone (3 calls), same images, same run",
            "target": None,  # for comparison
        },
    ]


def table_rows() -> list[dict]:
    """One row for the common benchmark table, measured in this call (interleaved rounds)."""
    return rows_from(measure()[0])


def main() -> None:
    """Measure and print."""
    median, median_cpu, times = measure()
    load_avg = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"perception benchmark: 3 images 160x120 ({', '.join(CAMERAS)})")
    print(f"  noisy set: {', '.join(NOISY)}; rendered poses (tests/fixtures/rendered/): {', '.join(RENDERED)}")
    print(f"  cpus {os.cpu_count()}, load average {load_avg:.2f}, opencv {cv2.__version__}, numpy {np.__version__}")
    print(f"  {'':40s} {'median':>8s} {'p5':>8s} {'cpu med':>8s}  (us per call, {ROUNDS * CALLS} calls)")
    for name, (w, _) in times.items():
        p5 = float(np.percentile(w, 5)) * 1e6
        print(f"  {name:40s} {median[name]:8.1f} {p5:8.1f} {median_cpu[name]:8.1f}")
    print("  (perceive_batch: per pose, 4 poses per call, half of them noisy;")
    print("   before: the per-image, per-colour labelling of tests/perception_reference.py)")
    pairs = [("fixtures", "perceive", "perceive_opencv", "perceive before"),
             ("noisy", "perceive noisy", "opencv noisy", "before noisy")]
    pairs += [(pose, f"perceive {pose}", f"opencv {pose}", f"before {pose}") for pose in RENDERED]
    print("  ratio to cvtColor x3 (wall, cpu): perceive (compiled runs) | perceive_opencv (one pass) | before")
    for label, *names in pairs:
        ratios = [(median[n] / median["cvtColor x3"], median_cpu[n] / median_cpu["cvtColor x3"]) for n in names]
        verdict = "yes" if ratios[0][0] <= TARGET else "NO"
        print(f"    {label:32s} " + " | ".join(f"{w:5.2f} {c:5.2f}" for w, c in ratios) + f"  within {TARGET}: {verdict}")
    print("table rows:")
    for row in rows_from(median):
        print(f"  {row}")


if __name__ == "__main__":
    main()
