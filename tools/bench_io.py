"""Benchmark: CSV and NPZ load and save of a 1 h, 100 Hz demonstration (issue 14, point 3).

The goal: ``ifrecon.load`` and ``ifrecon.save`` of a CSV at ≥ 1 000 000 samples/s each,
in-process, with an exact round trip. Three layouts of 360 000 rows (``--hours``): ``plain``,
the 10 columns ``tools/bench_e2e.py`` writes (time, pose, gripper, mode); ``joints``, plus a
clearance and seven joint angles (18 columns, as ``tools/bench_csv_memory.py``); ``lifted``,
plus the seven mask columns of a lifted demonstration (25 columns).

Each figure is one operation in a fresh process, repeated ``--repeat`` times (median): the
old way and the new side by side. The old way is the code this replaced, rebuilt here on the
new module: ``np.loadtxt(delimiter=",", comments=None)`` for the rows (and the same
row-by-row fallback), and Python's ``repr()`` of every float written through a text handle.
NPZ: the current reader (zipfile, every member copied once, then the demonstration's copy),
and a reader that memory-maps the archive and views each stored member in place (not
adopted: the demonstration copies every array anyway and the mapped pages count as resident,
so the peak stays; and a file cut short meanwhile would kill the process with SIGBUS).

Time: wall clock of the call [s] and CPU time of the process during it (user + system, all
threads) [s], samples/s from the wall clock; the new way's first call imports pyarrow (about
0.05 s and 25 MB of its libraries), which these figures include. Memory: peak resident set
size during the call above the resident size before it [MB], read from ``/proc/self/status``
(``VmHWM``, reset just before the call through ``/proc/self/clear_refs``);
``getrusage().ru_maxrss`` is no good here: a child started by a large parent inherits the
parent's peak through exec. The machine's
load average is printed before and after: on a shared 2-core machine a busy other core halves
the multithreaded figures, the CPU times are the steadier figure.

Run: ``python tools/bench_io.py [--hours H] [--repeat N] [--layouts plain,joints,lifted]
[--keep DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

IO_RATE = 1_000_000.0  # samples/s, the goal for CSV load and save
LAYOUTS = ("plain", "joints", "lifted")

CHILD = r'''
import io, json, os, sys, time, warnings
import numpy as np
import ifrecon
import ifrecon.io.csv_format as fmt

op, way, src, dst = sys.argv[1:5]


def old_parse(path, rows_at, n_fields, groups):
    """The replaced fast path: numpy's C parser over the rows (None: the slow path reads).

    The rows as one (N, fields) array, its columns views of it and the groups of columns
    stacked into new arrays, as the old reader and demonstration did.
    """
    with open(path, "rb") as raw:
        if raw.read(3) == b"\xef\xbb\xbf":
            rows_at += 3
        raw.seek(rows_at)
        f = io.TextIOWrapper(raw, encoding="utf-8", newline="")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                data = np.loadtxt(f, delimiter=",", dtype=np.float64, ndmin=2, comments=None)
        except ValueError:
            return None
    if data.shape[0] and data.shape[1] != n_fields:
        return None
    data = data.reshape(-1, n_fields)
    return {name: data[:, idx[0]:idx[0] + 1] if len(idx) == 1
            else np.stack([data[:, j] for j in idx], axis=1) for name, idx in groups.items()}


def old_rows(handle, columns, n):
    """The replaced writer: repr() of every float, str() of every integer, a block at a time."""
    text = io.TextIOWrapper(handle, encoding="utf-8", newline="", write_through=True)
    for start in range(0, n, 8192):
        block = slice(start, start + 8192)
        cols = [[str(v) for v in a[block].tolist()] if a.dtype.kind in "iub"
                else [repr(v) for v in a[block].tolist()] for a in columns]
        text.writelines(",".join(row) + "\n" for row in zip(*cols))
    text.detach()


def mmap_npz(path):
    """NPZ members viewed in place in a memory map of the archive (stored members only)."""
    import mmap, struct, zipfile
    from ifrecon.core.demonstration import Demonstration
    from ifrecon.io.npz_format import meta_interface, read_meta
    arrays = {}
    with open(path, "rb") as fh, zipfile.ZipFile(fh) as z:
        mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        for info in z.infolist():
            with z.open(info) as f:
                np.lib.format.read_magic(f)
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                header = f.tell()
            fh.seek(info.header_offset + 26)
            name_len, extra_len = struct.unpack("<HH", fh.read(4))
            start = info.header_offset + 30 + name_len + extra_len + header
            arr = np.frombuffer(mm, dtype=dtype, count=int(np.prod(shape)), offset=start)
            arrays[info.filename[:-4]] = arr.reshape(shape, order="F" if fortran else "C")
    meta = read_meta(arrays, path)
    return Demonstration(arrays["time"], arrays["position"], arrays["orientation"],
                         arrays["gripper"], arrays["mode"], meta_interface(meta, path, None),
                         mask=arrays["mask"], clearance=arrays.get("clearance"),
                         joints=arrays.get("joints"))


def status(key):
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith(key + ":"))


if op == "csv-save":
    demo = ifrecon.load(src.replace(".csv", ".npz"))
    if way == "old":
        fmt._write_rows = old_rows
    run = lambda: ifrecon.save(demo, dst, overwrite=True)
elif op == "csv-load":
    if way == "old":
        fmt._parse_arrow = old_parse
    run = lambda: ifrecon.load(src)
else:
    run = (lambda: mmap_npz(src)) if way == "mmap" else (lambda: ifrecon.load(src))
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # the peak resident size starts again from the current one
before = status("VmRSS")
c0, t0 = os.times(), time.perf_counter()
result = run()
seconds, c1 = time.perf_counter() - t0, os.times()
print(json.dumps({"seconds": seconds, "cpu": c1.user + c1.system - c0.user - c0.system,
                  "before": before, "peak": status("VmHWM")}))
'''
"""One timed operation: ``op way src dst``; prints seconds, CPU seconds and memory."""


def make_demo(layout: str, n: int) -> object:
    """A ``layout`` demonstration of ``n`` samples at 100 Hz (a random walk around a pose)."""
    from ifrecon import Demonstration

    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.01
    mode = (np.arange(n) // 150) % 6 + 1
    position = np.cumsum(rng.normal(0, 1e-4, (n, 3)), axis=0) + np.array([0.3, 0.0, 0.3])
    angle = np.cumsum(rng.normal(0, 1e-4, (n, 3)), axis=0)
    half = np.linalg.norm(angle, axis=1, keepdims=True) / 2
    axis = angle / np.maximum(2 * half, 1e-300)
    orientation = np.c_[axis * np.sin(half), np.cos(half)]
    gripper = np.clip(np.sin(t / 60), 0, 1)
    extra: dict[str, object] = {}
    if layout != "plain":
        extra = {"clearance": np.abs(position[:, 2]), "joints": rng.uniform(-1, 1, (n, 7))}
    if layout == "lifted":
        from ifrecon.core.interface import load_interface

        iface = load_interface("sip-puff")
        mask = iface.mask(mode).copy()
        lifted = (np.arange(n) // 700) % 3 == 0
        mask[lifted] = mask[lifted] | np.roll(mask[lifted], 1, axis=1)
        mode = np.where(lifted, 0, mode)
        extra["mask"] = mask
    return Demonstration(t, position, orientation, gripper, mode, "sip-puff", **extra)


def measure(op: str, way: str, src: Path, dst: Path, repeat: int) -> dict[str, float]:
    """Median figures of ``repeat`` fresh processes running one operation."""
    runs = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-c", CHILD, op, way, str(src), str(dst)],
                             capture_output=True, text=True, check=False)
        if out.returncode:
            raise RuntimeError(f"{op} {way} failed:\n{out.stderr}")
        runs.append(json.loads(out.stdout.splitlines()[-1]))
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]} | {
        "best": min(r["seconds"] for r in runs), "extra": statistics.median(
            r["peak"] - r["before"] for r in runs)}


def main() -> None:
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--layouts", default=",".join(LAYOUTS))
    parser.add_argument("--keep", type=Path, help="write the demos here (kept) instead of /tmp")
    args = parser.parse_args()
    from ifrecon import load, save

    n = int(args.hours * 3600 * 100)
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs; {n} samples, "
          f"median of {args.repeat} fresh processes each")
    print(f"{'layout':7} {'operation':9} {'way':5} {'wall s':>7} {'best s':>7} {'CPU s':>6} "
          f"{'samples/s':>10} {'extra MB':>8} {'file MB':>8}  goal")
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for layout in args.layouts.split(","):
            demo = make_demo(layout, n)
            csv, npz = folder / f"{layout}.csv", folder / f"{layout}.npz"
            save(demo, csv, overwrite=True)
            save(demo, npz, overwrite=True)
            back = load(csv)
            fields = ("time", "position", "orientation", "gripper", "mode", "mask",
                      "clearance", "joints")
            exact = all(_bits(getattr(back, f)) == _bits(getattr(demo, f)) for f in fields)
            size = {"csv": csv.stat().st_size / 1e6, "npz": npz.stat().st_size / 1e6}
            figures = {}
            for op, ways in (("csv-load", ("old", "new")), ("csv-save", ("old", "new")),
                             ("npz-load", ("zip", "mmap"))):
                src = npz if op == "npz-load" else csv
                for way in ways:
                    r = figures[way] = measure(op, way, src, folder / f"out_{layout}.csv",
                                               args.repeat)
                    rate = n / r["seconds"]
                    goal = "" if op == "npz-load" or way == "old" else (
                        "met" if rate >= IO_RATE else "NOT met")
                    print(f"{layout:7} {op:9} {way:5} {r['seconds']:7.3f} {r['best']:7.3f} "
                          f"{r['cpu']:6.2f} {rate:10,.0f} {r['extra'] / 1e6:8.0f} "
                          f"{size[op[:3]]:8.1f}  {goal}", flush=True)
            print(f"{layout:7} round trip of the new CSV bit-exact: {exact}; npz mmap "
                  f"against zip: peak {figures['mmap']['extra'] / figures['zip']['extra']:.2f}"
                  f"x, time {figures['mmap']['seconds'] / figures['zip']['seconds']:.2f}x")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


def _bits(a: np.ndarray | None) -> bytes | None:
    return None if a is None else np.ascontiguousarray(a).tobytes()


if __name__ == "__main__":
    main()
