"""LICENSE and CITATION.cff: MIT, the copyright of "The WakeSteer developers", the software's
version the project's (CMakeLists.txt), and the paper as the preferred citation with its authors
in order. CITATION.cff is read as the flat key: value lines it is written in (no YAML parser is a
dependency)."""
import pathlib
import re
import tomllib

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER_TITLE = "Hierarchical RL-MPC Control for Dynamic Wake Steering in Wind Farms"


def _cff():
    text = (REPO_ROOT / "CITATION.cff").read_text(encoding="utf-8")
    top = dict(re.findall(r"^([a-z-]+):[ \t]*(.*)$", text, flags=re.M))
    pref = text[text.index("\npreferred-citation:"):]
    return text, top, pref


def _unquote(v):
    return v.strip().strip('"')


def test_license_is_mit_of_the_wakesteer_developers():
    lines = (REPO_ROOT / "LICENSE").read_text().splitlines()
    assert lines[0] == "MIT License"
    assert re.fullmatch(r"Copyright \(c\) 20\d\d(-20\d\d)? The WakeSteer developers", lines[2])
    assert "Permission is hereby granted, free of charge" in "\n".join(lines)
    assert tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]["license"] == {"text": "MIT"}


def test_citation_names_the_software_and_prefers_the_paper():
    text, top, pref = _cff()
    for key in ("cff-version", "message", "title", "authors", "type", "version", "license", "preferred-citation"):
        assert key in top, f"CITATION.cff has no '{key}'"
    assert _unquote(top["cff-version"]) == "1.2.0" and _unquote(top["type"]) == "software"
    assert _unquote(top["license"]) == "MIT"
    project_version = re.search(r"project\(wakesteer VERSION ([0-9.]+)", (REPO_ROOT / "CMakeLists.txt").read_text())
    assert _unquote(top["version"]) == project_version.group(1), "CITATION.cff's version is not the project's"
    software_authors = text[text.index("\nauthors:"):text.index("\nversion:")]
    assert '- name: "The WakeSteer developers"' in software_authors
    assert f'title: "{PAPER_TITLE}"' in pref
    assert re.findall(r'family-names: "([^"]+)"', pref) == ["Nilsen", "Åstrand", "Göçmen", "Réthoré"]
    assert re.findall(r'given-names: "([^"]+)"', pref) == ["Marcus Binder", "Teodor Olof Benedict", "Tuhfe",
                                                            "Pierre-Elouan"]
