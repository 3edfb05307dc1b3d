"""The Python package's folders are its layers: a module imports only from its own layer or a lower
one, never from a peer (another layer of the same rank), and no modules import each other in a
circle. Read from the sources with ast (nothing is imported), function-level imports included:
a lazy import is still a dependency."""
import ast
import pathlib

import pytest

PACKAGE_DIR = pathlib.Path(__file__).resolve().parents[2] / "python" / "wakesteer"
# Bottom up. Layers of one rank are peers: neither imports the other.
LAYER_RANKS = {
    "common": 0,       # paths, angles, JSON reports
    "libwake": 1,      # the steady wake model's binding
    "steady": 2,       # wind roses, AEP
    "bus": 2,          # the LCM client, the processes, logs
    "envs": 3,         # Gymnasium / PettingZoo envs, the closed loop
    "rl": 4,           # SAC, checkpoints, export, the farm training
    "evaluation": 5,   # eval, benchmark, reproduce, lut, ...
    "reliability": 5,  # fault trials, hil, soak, failures
    "figures": 5,
    "bench": 6,
    "cli": 7,          # the command line, and the package's own __init__ / __main__
}


def module_name(path: pathlib.Path, package_dir: pathlib.Path) -> str:
    parts = ["wakesteer", *path.relative_to(package_dir).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1 or parts[1] in ("__main__",) or parts[1] not in LAYER_RANKS:
        return "cli"  # the root package and its top-level modules
    return parts[1]


def imported_modules(source: str, module: str, is_package: bool) -> set:
    """The wakesteer modules `module` imports, each `from X import name` as X.name (import_graph
    takes X where X.name is no module of the tree)."""
    found = set()
    base = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "wakesteer"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                target = ".".join(base[:len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] == "wakesteer":
                found |= {f"{target}.{a.name}" for a in node.names}
    return found


def import_graph(package_dir: pathlib.Path) -> dict:
    sources = {module_name(p, package_dir): p for p in package_dir.rglob("*.py")}
    graph = {}
    for mod, path in sources.items():
        deps = imported_modules(path.read_text(), mod, path.name == "__init__.py")
        # a name that is no module of the tree is an attribute of the module before it
        resolved = {d if d in sources else d.rpartition(".")[0] for d in deps}
        graph[mod] = {d for d in resolved if d in sources} - {mod}
    return graph


def layer_violations(graph: dict) -> list:
    bad = []
    for mod, deps in graph.items():
        here = layer_of(mod)
        for dep in deps:
            there = layer_of(dep)
            if dep == "wakesteer" or there == here:
                continue
            if LAYER_RANKS[there] >= LAYER_RANKS[here]:
                kind = "a peer" if LAYER_RANKS[there] == LAYER_RANKS[here] else "a higher layer"
                bad.append(f"{mod} ({here}) imports {dep} ({there}): {kind}")
    return sorted(bad)


def cycles(graph: dict) -> list:
    """Each import circle once, as the list of its modules (Tarjan's strongly connected components)."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_every_subpackage_is_a_known_layer():
    folders = {p.name for p in PACKAGE_DIR.iterdir() if (p / "__init__.py").is_file()}
    assert folders <= set(LAYER_RANKS), folders - set(LAYER_RANKS)


def test_imports_point_down_only():
    assert layer_violations(import_graph(PACKAGE_DIR)) == []


def test_no_import_circle():
    assert cycles(import_graph(PACKAGE_DIR)) == []


def _tree(tmp_path, files: dict) -> pathlib.Path:
    root = tmp_path / "wakesteer"
    for rel, text in {"__init__.py": "", **files}.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


@pytest.mark.parametrize("files, says", [
    ({"bus/__init__.py": "", "bus/protocol.py": "from wakesteer.rl import sac\n",
      "rl/__init__.py": "", "rl/sac.py": ""}, "wakesteer.bus.protocol (bus) imports wakesteer.rl.sac (rl): a higher layer"),
    ({"bus/__init__.py": "", "bus/protocol.py": "def f():\n    import wakesteer.steady.aep\n",
      "steady/__init__.py": "", "steady/aep.py": ""}, "wakesteer.bus.protocol (bus) imports wakesteer.steady.aep (steady): a peer"),
])
def test_the_check_finds_an_upward_or_sideways_import(tmp_path, files, says):
    assert layer_violations(import_graph(_tree(tmp_path, files))) == [says]


def test_the_check_finds_a_circle(tmp_path):
    root = _tree(tmp_path, {"rl/__init__.py": "", "rl/sac.py": "from . import checkpoint\n",
                            "rl/checkpoint.py": "from .loop import x\n", "rl/loop.py": "from wakesteer.rl import sac\n"})
    assert cycles(import_graph(root)) == [["wakesteer.rl.checkpoint", "wakesteer.rl.loop", "wakesteer.rl.sac"]]
