#!/usr/bin/env python3
"""firmware report: the controller firmware's memory map.

Sections (.text, .rodata, .data, .bss and the rest) of the aarch64 controller, of libwake and of
the libraries it loads; then for each farm (row3, grid4x4, hornsrev1) one closed-loop case of the
monitor build (wakesteer-controller-monitor: the controller's code with controller/firmware/
monitor.c linked in) under qemu-aarch64 against the native simulator, mpc-ideal at wd 270 (and
the shipped SAC-MPC on row3): heap in use at the end of init, every allocation after init by
where it was made, and each thread's stack high-water mark (stacks painted before the thread
runs). The same cases natively with --native too. One JSON object; --markdown writes the docs'
table.
"""
from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from firmware_common import aarch64_program, firmware_build_dir, provenance, mode_policy  # noqa: E402
from monitor_run import run_case  # noqa: E402

from wakesteer.common.jsonreport import emit  # noqa: E402

FARMS = ("row3", "grid4x4", "hornsrev1")
NAMED = (".text", ".rodata", ".data", ".bss")
# the libraries the firmware loads, as the aarch64 loader finds them
TARGET_LIBS = {"liblcm": "sysroot/usr/lib/aarch64-linux-gnu/liblcm.so.1"}


def sections(path: pathlib.Path, size_tool: str) -> dict:
    """The named sections' sizes and the sum of every other allocated one (bytes)."""
    out = subprocess.run([size_tool, "-A", str(path)], capture_output=True, text=True, check=True).stdout
    sizes = {name: 0 for name in NAMED}
    other = 0
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0].startswith(".") and parts[1].isdigit():
            name, size, addr = parts[0], int(parts[1]), int(parts[2])
            if name in sizes:
                sizes[name] += size
            elif addr != 0:  # loaded (not .comment, debug)
                other += size
    return {**sizes, "other_loaded": other}


def image(native: bool) -> dict:
    if native:
        from wakesteer.common.paths import build_dir
        root, tool = build_dir(), "size"
        exe = root / "controller" / "process" / "wakesteer-controller"
        libs = {}
    else:
        root, tool = firmware_build_dir(), "aarch64-linux-gnu-size"
        exe = aarch64_program("wakesteer-controller")
        libs = {k: (root / v if not v.startswith("/") else pathlib.Path(v)) for k, v in TARGET_LIBS.items()}
    libwake = sorted((root / "libwake").glob("libwake.so.*.*.*"))
    parts = {"wakesteer-controller": exe, **({"libwake": libwake[0]} if libwake else {}), **libs}
    return {name: {"file": str(p), **sections(p.resolve(), tool)} for name, p in parts.items()}


def by_origin(callers) -> dict:
    """Allocations after init per library (the monitor names the calling function's library)."""
    out = {}
    for c in callers:
        lib = c["library"]
        out[lib] = out.get(lib, 0) + c["allocations"]
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def case(mode: str, farm: str, native: bool, duration_s: float) -> dict:
    r = run_case(mode, farm, 270.0, burn_in_s=300.0, duration_s=duration_s, count_insns=False, native=native)
    return {"farm": farm, "mode": mode, "target": "x86-64" if native else "aarch64 (qemu-aarch64)",
            "wd_deg": 270.0, "heap": r["heap"], "allocations_after_init_by_library": by_origin(r["allocations_after_init_by_caller"]),
            "allocations_after_init_by_caller": r["allocations_after_init_by_caller"],
            "stacks": r["stacks"], "decisions": r["decisions"], "messages_handled": r["messages_handled"]}


def markdown(report: dict) -> str:
    kib = lambda b: f"{b / 1024:.1f}"  # noqa: E731
    lines = ["| part | .text KiB | .rodata KiB | .data KiB | .bss KiB | other loaded KiB |", "|---|---:|---:|---:|---:|---:|"]
    for name, s in report["image_aarch64"].items():
        lines.append(f"| {name} | {kib(s['.text'])} | {kib(s['.rodata'])} | {kib(s['.data'])} | {kib(s['.bss'])} | "
                     f"{kib(s['other_loaded'])} |")
    lines += ["", "| farm | mode | target | heap at end of init KiB | allocations in init | after init: all "
              "(main thread) | after init by library | stack main KiB | stack LCM thread KiB |",
              "|---|---|---|---:|---:|---:|---|---:|---:|"]
    for c in report["cases"]:
        h, st = c["heap"], c["stacks"]
        libs = ", ".join(f"{k} {v}" for k, v in c["allocations_after_init_by_library"].items()) or "none"
        others = " / ".join(kib(s["high_water_bytes"]) for s in st[1:]) or "-"
        lines.append(f"| {c['farm']} | {c['mode']} | {c['target']} | {kib(h['in_use_at_end_of_init_bytes'])} | "
                     f"{h['allocations_in_init']} | {h['allocations_after_init']} ({h['allocations_after_init_main_thread']}) | "
                     f"{libs} | {kib(st[0]['high_water_bytes'])} | {others} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="wakesteer firmware report", description=__doc__.split("\n\n")[0],
                                 epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--farms", default=",".join(FARMS), help=f"comma list (default {','.join(FARMS)})")
    ap.add_argument("--duration", type=float, default=1000.0, help="seconds after the 300 s burn-in")
    ap.add_argument("--native", action="store_true", help="the same cases with the native build as well")
    ap.add_argument("--json", help="write the result here as well")
    ap.add_argument("--markdown", help="write the docs' tables here")
    args = ap.parse_args(argv)
    farms = [f for f in args.farms.split(",") if f]
    if not farms or any(f not in FARMS for f in farms):
        ap.error(f"--farms: choose from {', '.join(FARMS)}")
    if args.duration <= 0:
        ap.error("--duration must be > 0")
    runs = [("mpc-ideal", f) for f in farms] + ([("mpc-policy", "row3")] if "row3" in farms else [])
    cases = [case(m, f, False, args.duration) for m, f in runs]
    if args.native:
        cases += [case(m, f, True, args.duration) for m, f in runs]
    report = {"tool": "wakesteer firmware report", **provenance([mode_policy("mpc-policy")] if "row3" in farms else []),
              "burn_in_s": 300.0, "duration_s": args.duration,
              "image_aarch64": image(False), "image_x86_64": image(True), "cases": cases}
    emit(report, args.json)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
