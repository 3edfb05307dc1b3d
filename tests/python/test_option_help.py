"""Every command-line option of the project's Python tools has a help text: each add_argument
call (argparse) in the project's Python files carries help=, so `--help` explains every flag."""
import ast
import pathlib

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
SOURCE_DIRS = ("python", "tools", "examples")
# Being reworked by other changes right now; their options get their help there.
NOT_YET = {"python/wakesteer/evaluation/eval.py", "python/wakesteer/evaluation/benchmark.py"}


def options_without_help(source: str, name: str = "<source>") -> list:
    found = []
    for node in ast.walk(ast.parse(source, filename=name)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "add_argument":
            if not any(k.arg == "help" for k in node.keywords):
                flag = node.args[0].value if node.args and isinstance(node.args[0], ast.Constant) else "?"
                found.append(f"{name}:{node.lineno}: {flag}")
    return found


def test_every_option_has_a_help_text():
    missing = []
    for d in SOURCE_DIRS:
        for path in sorted((REPO_ROOT / d).rglob("*.py")):
            rel = str(path.relative_to(REPO_ROOT))
            if rel not in NOT_YET:
                missing += options_without_help(path.read_text(), rel)
    assert not missing, "options without help=:\n" + "\n".join(missing)


@pytest.mark.parametrize("source, count", [
    ('ap.add_argument("--seed", type=int, default=1)\n', 1),
    ('ap.add_argument("run_dir")\nap.add_argument("--out", help="the picture")\n', 1),
    ('ap.add_argument("--seed", type=int, default=1, help="the seed")\n', 0),
])
def test_the_check_finds_an_option_without_help(source, count):
    assert len(options_without_help(source)) == count
