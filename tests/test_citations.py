"""One registry of references, cited by key: each reference once in a run's list, the
geometry's references in the knee's, BibTeX out, unknown keys refused where they are
written, and no source that points outside the repository."""
from __future__ import annotations

import re
import textwrap

import pytest
import yaml

from conftest import REPO
from orchestrator.cli import main
from orchestrator.citations import scenario_keys
from orchestrator.scenario import SCENARIOS_DIR, find_scenario, load_scenario
from units import citations, registry
from units.citations import REFERENCES, UnknownReference, parse_bibtex
from units.contract import Declaration
from units.knee import parameter_sets
from units.knee.geometry import natural, tka
from units.knee.unit import MODELS, KneeUnit

LINE = re.compile(r"^\[(\d+)\] (.+)$")


def listed(capsys, *args: str) -> list[str]:
    assert main(["citations", *args]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert all(LINE.match(line) for line in lines), lines
    assert [int(LINE.match(line).group(1)) for line in lines] == list(range(1, len(lines) + 1))
    return [LINE.match(line).group(2) for line in lines]


def test_each_reference_is_listed_once(capsys):
    keys = scenario_keys(load_scenario(find_scenario("mlr_deep_knee_bend")))
    lines = listed(capsys, "mlr_deep_knee_bend")
    assert len(lines) == len(keys) == len(set(keys))
    titles = [REFERENCES[k].title for k in keys if REFERENCES[k].title]
    assert len(titles) == len(set(titles))
    assert lines == [REFERENCES[k].text() for k in keys]
    # the two references that used to come three and two times, under different spellings
    assert sum("Ali AA (2017)" in line for line in lines) == 1
    assert sum(line.startswith("Lenhart RL") for line in lines) == 1


def test_a_reference_line_reads_as_a_reference():
    assert REFERENCES["Blankevoort1991"].text() == (
        "Blankevoort L, Huiskes R (1991) Ligament-bone interaction in a three-dimensional "
        "model of the knee. Journal of Biomechanical Engineering 113(3):263–269.")
    assert REFERENCES["Fregly2012"].authors().endswith("Lloyd DG et al.")


@pytest.mark.parametrize("model", MODELS)
def test_the_geometry_references_reach_the_knee_declaration(model):
    cited = KneeUnit.declare(model=model).citations
    assert set(natural.CITATIONS) <= set(cited)
    assert len(natural.CITATIONS) == 29
    if model.startswith("tka"):
        assert tka.FREGLY in cited
    assert set(parameter_sets.get("Lenhart2015").CITATIONS) <= set(cited)


def test_bibtex_parses_back(capsys):
    keys = scenario_keys(load_scenario(find_scenario("mlr_deep_knee_bend")))
    assert main(["citations", "mlr_deep_knee_bend", "--bibtex"]) == 0
    out = capsys.readouterr().out
    entries = parse_bibtex(out)
    assert list(entries) == keys
    assert [e.title for e in entries.values()] == [REFERENCES[k].title for k in keys]
    assert all(dict(e.fields) == dict(REFERENCES[k].fields) for k, e in entries.items())
    assert out.count("\n@") + out.startswith("@") == len(keys)


def test_the_registry_file_parses_back_from_its_own_bibtex():
    again = parse_bibtex("\n".join(r.bibtex() for r in REFERENCES.values()))
    assert {k: dict(r.fields) for k, r in again.items()} == \
        {k: dict(r.fields) for k, r in REFERENCES.items()}


def test_an_unknown_key_in_a_scenario_names_file_and_line(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent("""\
        kneecosim: 1
        citations:
          - Ali2017
          - Lenhrt2015
        units:
          plant: {unit: first_order}
        step_size: 0.1
        stop_time: 1.0
        """))
    assert main(["citations", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:4: citations.1" in err and "'Lenhrt2015'" in err
    assert "did you mean Lenhart2015" in err
    assert main(["validate", str(path)]) == 2


def test_an_unknown_key_in_a_declaration_fails_naming_it():
    with pytest.raises(UnknownReference, match=r"unit 'x'.*'Nobody1999'"):
        Declaration("x", "", (), (), (), {}, ("Ali2017", "Nobody1999"))
    assert Declaration("x", "", (), (), (), {}, ("Ali2017", "Ali2017")).citations == \
        ("Ali2017",)


def test_every_key_used_anywhere_resolves():
    from orchestrator.importers import opensim_jam
    from units.musculoskeletal import default_model
    used = [*natural.CITATIONS, *opensim_jam._CITATIONS, *default_model.CITATIONS, tka.FREGLY,
            tka.JAM_RESOURCES]
    for name in parameter_sets.names():
        used += parameter_sets.get(name).CITATIONS
        used += KneeUnit.declare(ligament_set=name).citations
    for name in registry.names():
        used += registry.get(name).declare().citations
    for path in sorted(SCENARIOS_DIR.glob("*.yaml")):
        keys = yaml.safe_load(path.read_text())["citations"]
        assert keys, path
        used += keys
    assert citations.check(used)
    cited = set(used)
    assert cited <= set(REFERENCES)
    # the registry holds only what is cited (by a declaration or in a value's source), and
    # each work once
    code = " ".join(p.read_text(encoding="utf-8") for top in ("units", "orchestrator")
                    for p in (REPO / top).rglob("*.py"))
    unused = {k for k in set(REFERENCES) - cited if not re.search(rf"\b{k}\b", code)}
    assert unused == set()
    titles = [r.title for r in REFERENCES.values() if r.title]
    assert len(titles) == len(set(titles))
    dois = [r.field("doi") for r in REFERENCES.values() if r.field("doi")]
    assert len(dois) == len(set(dois))


def test_no_source_points_outside_the_repository():
    # assembled so that this file does not match itself
    outside = re.compile("knee" + "-reference|" + r"reference[\s\"']*" + "§")
    files = [REPO / "README.md"] + [
        p for top in ("units", "orchestrator", "fmus", "scenarios", "tests")
        for p in (REPO / top).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
        and p.suffix in (".py", ".yaml", ".json", ".md", ".bib", ".txt")]
    hits = [f"{p.relative_to(REPO)}:{text[:m.start()].count(chr(10)) + 1}"
            for p in files for text in [p.read_text(encoding="utf-8")]
            for m in outside.finditer(text)]
    assert hits == []


def test_list_shows_each_parameter_set_with_its_reference(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"Lenhart2015\s+Lenhart RL, Kaiser J", out)
