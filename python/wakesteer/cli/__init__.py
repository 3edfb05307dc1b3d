"""`wakesteer`, the command line: one parser whose sub-commands are the project's commands
(commands.txt, which the launcher tools/wakesteer reads too). A command's own options are its
module's (`wakesteer eval --help` is wakesteer.evaluation.eval's parser); the parser here knows the
commands, the demo's and the test's options, and where each command runs: in this process, in a
private LCM network namespace, or as one of the built binaries. Nothing heavy is imported before
a command is chosen, so every --help answers at once."""
from __future__ import annotations

import argparse
import importlib
import pathlib
import re
import sys

TABLE = pathlib.Path(__file__).resolve().parent / "commands.txt"

# Commands that are a module's main(argv): (module, runs in a private LCM namespace).
MODULES = {
    "eval": ("wakesteer.evaluation.eval", True),
    "replay": ("wakesteer.evaluation.replay", True),
    "failures": ("wakesteer.reliability.failures", True),
    "fault-trials": ("wakesteer.reliability.fault_trials", False),  # each trial makes its own
    "soak": ("wakesteer.reliability.soak", True),
    "hil": ("wakesteer.reliability.hil", True),
    "export": ("wakesteer.rl.export", False),
    "train": ("wakesteer.rl.farm", True),
    "reproduce": ("wakesteer.evaluation.reproduce", True),
    "estimate-sweep": ("wakesteer.evaluation.estimate_sweep", True),
    "benchmark": ("wakesteer.evaluation.benchmark", True),
    "lut": ("wakesteer.evaluation.lut", False),
    "aep": ("wakesteer.evaluation.aep", False),  # its dynamic mode runs processes: see _namespace_needed
    "plot-run": ("wakesteer.figures.plot_run", False),
    "ablation": ("wakesteer.evaluation.ablation", False),
    "wake-eval": ("wakesteer.evaluation.wake_eval", False),
    "sim-figures": ("wakesteer.figures.sim_figures", False),
}
# Commands that sign by default: without --key or WAKESTEER_KEY_FILE a key is made for the run.
SIGNED_BY_DEFAULT = {"demo", "hil", "fault-trials"}
HELP_WITHOUT_ARGS = {"lut", "replay"}  # nothing to do without arguments: their usage
# Commands that are a built binary: (binary, runs in a private LCM namespace).
BINARIES = {"sim": ("wakesteer-sim", True), "controller": ("wakesteer-controller", True),
            "mpc-cost": ("wakesteer-mpc-cost", False)}
# bench KIND: a module (with the binary it times, if any) or a binary.
BENCH_MODULES = {"wake": ("wakesteer.bench.wake", "wakesteer-bench-wake", False),
                 "train": ("wakesteer.bench.train", None, True),
                 "aep": ("wakesteer.bench.aep", None, False),
                 "sign": ("wakesteer.bench.sign", None, True),
                 "aep-ray": ("wakesteer.bench.aep_ray", None, False)}
BENCH_BINARIES = {"sim": "wakesteer-bench-sim", "mpc": "wakesteer-bench-mpc"}
BENCH_USAGE = """usage: wakesteer bench wake [--repeats N] [--model NAME] [--pywake-python PATH]
       wakesteer bench sim [--sim-seconds S]
       wakesteer bench mpc [--solves N3 N16 | --layout L [--turbine T] [--solves N]]
       wakesteer bench train [--envs N] [--warmup N] [--learn N] [--modes sac-mpc,sac-rl] [--sim-workers 1,2 [--repeat R]]
       wakesteer bench aep [--models A,B] [--repeats N] [--pywake-python PATH] [--json OUT]
       wakesteer bench sign [--messages N] [--steps N] [--rounds R] [--skip paced|train] [--json OUT]
       wakesteer bench aep-ray [--sectors N] [--hr1-sectors N] [--project-nodes 1,8,64] [--json OUT]
Each prints one JSON line: libwake's timings (and PyWake's with ratios when PyWake is
importable); the simulator's real-time factors, 30-env throughput and peak memory; the MPC's
solve times; the trainer's env steps/s, updates/s and the projected 500 k-step wall time;
Horns Rev 1's steady AEP over its wind rose, libwake against PyWake in the same run (ratio);
the message signatures' cost: MAC us a message and a cycle, the paced controller's p99 and the
trainer's throughput, unsigned and signed in the same run; the dynamic AEP campaign serially
and on Ray (1, 2 workers), projected to Horns Rev 1 on a cluster."""
DEMO_EPILOG = """The simulator and the controller run as LCM processes in a private namespace (3 x DTU 10 MW,
5 D, 10 m/s, TI 7 %, wd 265/270/275, 300 s burn-in, 1000 s): greedy, the idealised MPC, the table
and the MPC on the adaptive estimate, SAC-MPC (the controller running models/sac-mpc/policy.bin in
C) and SAC-RL. Prints the table (gain, V30, max |yaw|), writes results/demo/, then libwake's
benchmark and the steady yaw optimum. With --layout / --turbine: greedy and the idealised MPC on
that farm; a shipped policy trained for another farm is left out with a line saying why, and so is
the steady yaw optimum of the paper's row. Its messages are signed: --key FILE, else
WAKESTEER_KEY_FILE, else a key made for the run."""


def read_table(path: pathlib.Path = TABLE) -> list:
    """[(name, needs, summary)] in the table's order."""
    rows = []
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, needs, summary = line.split("|", 2)
            rows.append((name, needs, summary))
    return rows


class Parser(argparse.ArgumentParser):
    """argparse, its errors one line `wakesteer: COMMAND: ...` (unknown options named so)."""

    def error(self, message):
        m = re.match(r"unrecognized arguments: (.*)", message)
        if m:
            message = f"unknown option '{m.group(1)}'"
        m = re.match(r"argument (--[\w-]+).*: expected one argument", message)
        if m:
            message = f"{m.group(1)} needs a value"
        m = re.match(r"argument COMMAND: invalid choice: '([^']*)'", message)
        if m:
            message = f"unknown command '{m.group(1)}'"
        self.print_usage(sys.stderr)
        where = self.prog.removeprefix("wakesteer").strip()
        self.exit(2, f"wakesteer: {where + ': ' if where else ''}{message}\n")


def build_parser() -> tuple:
    top = Parser(prog="wakesteer", formatter_class=argparse.RawDescriptionHelpFormatter,
                 description="WakeSteer: wake steering by hierarchical RL-MPC (simulator, controller, trainer over LCM).",
                 epilog="`wakesteer COMMAND --help` lists a command's options. Set-up, builds, the fuzz and the "
                        "firmware are the launcher's (tools/wakesteer in a clone).")
    subs = top.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    parsers = {}
    for name, _needs, summary in read_table():
        parsers[name] = subs.add_parser(name, help=summary, description=summary, add_help=name in ("demo", "test"))
    demo = parsers["demo"]
    demo.formatter_class = argparse.RawDescriptionHelpFormatter
    demo.epilog = DEMO_EPILOG
    demo.add_argument("--layout", help="the farm's layout, as eval takes it (row3, grid4x4, hornsrev1, 'x,y;...' [m], a CSV)")
    demo.add_argument("--turbine", help="the turbine, as eval takes it (dtu10mw, v80, a CSV)")
    demo.add_argument("--solve-budget-ms", help="the controller's per-solve budget (Horns Rev 1: 10000)")
    demo.add_argument("--key", metavar="FILE", help="the key its messages are signed with (default WAKESTEER_KEY_FILE, "
                                                    "else one made for the run)")
    test = parsers["test"]
    test.usage = "wakesteer test [-- PYTEST_ARGS...]"
    test.description = "Runs ctest (the build tree) and pytest (tests/python) inside a private network namespace."
    return top, parsers


def _help_requested(args: list) -> bool:
    return any(a in ("-h", "--help") for a in args)


def _namespace_needed(name: str, args: list, in_namespace: bool) -> bool:
    if name == "aep":
        return "dynamic" in args
    if name == "sim":
        return "--standalone" not in args
    return in_namespace


def _run_module(module: str, args: list, namespace: bool, run_key: bool = False) -> int:
    """module's main(args), in a private namespace when asked; with run_key (a command signed by
    default) under a key made for the run unless it is given one."""
    from wakesteer.cli import processes
    if _help_requested(args) or not run_key:
        if namespace and not _help_requested(args):
            processes.exec_argv(processes.namespaced(processes.module_argv(module, args)))
        return int(importlib.import_module(module).main(args) or 0)
    with processes.run_key(args):  # the key's folder is removed after the run: no exec
        if namespace:
            return processes.run_argv(processes.namespaced(processes.module_argv(module, args)))
        return int(importlib.import_module(module).main(args) or 0)


def _run_binary(name: str, binary: str, args: list, namespace: bool, summary: str) -> int:
    from wakesteer.cli import processes
    if _help_requested(args):
        return processes.binary_help(name, binary, summary)
    argv = [str(processes.binary_or_exit(binary)), *args]
    processes.exec_argv(processes.namespaced(argv) if namespace else argv)


def _run_bench(args: list, parser: Parser) -> int:
    from wakesteer.cli import processes
    if not args or args[0] in ("-h", "--help"):
        print(BENCH_USAGE)
        return 0
    kind, rest = args[0], args[1:]
    if kind in BENCH_BINARIES:
        return _run_binary(f"bench {kind}", BENCH_BINARIES[kind], rest, False, "a benchmark that prints one JSON line")
    if kind not in BENCH_MODULES:
        parser.error(f"unknown benchmark '{kind}' (known: wake, sim, mpc, train, aep, sign, aep-ray)")
    module, timed, namespace = BENCH_MODULES[kind]
    if timed and not _help_requested(rest):
        rest = ["--binary", str(processes.binary_or_exit(timed)), *rest]
    return _run_module(module, rest, namespace)


def _run_netns(args: list) -> int:
    from wakesteer.cli import processes
    if not args or args[0] in ("-h", "--help"):
        print("usage: wakesteer netns COMMAND [ARGS...]\nRuns COMMAND inside a private LCM network namespace "
              "(loopback only, ttl 0), or as it is when LCM_DEFAULT_URL is set.")
        return 0
    processes.exec_argv(processes.namespaced(args))


def _run_test(args: list, parser: Parser) -> int:
    from wakesteer.cli import processes
    if args and args[0] in ("-h", "--help"):
        parser.print_help()
        return 0
    if args and args[0] != "--":
        parser.error(f"unknown option '{args[0]}' (pass pytest options after --)")
    return processes.run_tests(args[1:])


def _run_demo(args: list, parser: Parser) -> int:
    from wakesteer.cli import processes
    a = parser.parse_args(args)
    farm = [x for flag, v in (("--layout", a.layout), ("--turbine", a.turbine), ("--solve-budget-ms", a.solve_budget_ms))
            if v is not None for x in (flag, v)]
    if a.key is not None:
        import os
        os.environ["WAKESTEER_KEY_FILE"] = a.key
    with processes.run_key([]):
        return processes.run_demo(farm, a.layout is not None or a.turbine is not None)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    top, parsers = build_parser()
    if not argv or argv[0] in ("-h", "--help", "help"):
        top.print_help()
        return 0
    name, rest = argv[0], argv[1:]
    if name not in parsers:
        top.error(f"unknown command '{name}'")
    summary = parsers[name].description
    if name in MODULES:
        module, namespace = MODULES[name]
        if name in HELP_WITHOUT_ARGS and not rest:
            rest = ["--help"]
        if name == "sim-figures" and not _help_requested(rest):
            from wakesteer.cli import processes
            rest = ["--binary", str(processes.binary_or_exit("wakesteer-sim")), *rest]
        elif name == "sim-figures":
            rest = ["--binary", "wakesteer-sim", *rest]
        return _run_module(module, rest, _namespace_needed(name, rest, namespace), name in SIGNED_BY_DEFAULT)
    if name in BINARIES:
        binary, namespace = BINARIES[name]
        return _run_binary(name, binary, rest, _namespace_needed(name, rest, namespace), summary)
    if name == "bench":
        return _run_bench(rest, parsers[name])
    if name == "netns":
        return _run_netns(rest)
    if name == "test":
        return _run_test(rest, parsers[name])
    if name == "demo":
        return _run_demo(rest, parsers[name])
    if name == "spy":
        from wakesteer.cli import spy
        return spy.main(rest)
    if name == "keygen":  # the launcher runs it without the venv; the same module here
        from wakesteer.bus import signing
        if not rest or _help_requested(rest):
            print("usage: wakesteer keygen FILE   (32 random bytes, mode 0600; an existing FILE is left alone)\n"
                  "Every process and tool takes it as --key FILE, or as WAKESTEER_KEY_FILE.")
            return 0
        return signing.main(["keygen", *rest])
    if _help_requested(rest):
        print(f"usage: tools/wakesteer {name} [options]\n  {summary}\n(the launcher's command: tools/wakesteer in a clone)")
        return 0
    parsers[name].error(f"{name} is the launcher's: run tools/wakesteer {name} in a clone")

