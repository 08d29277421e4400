"""docs/configuration.md is what benchmarks/config_reference.py writes from the parameter table
(sgg_config_field_*) and the header's comments: a field, range, default or comment changed
without regenerating the page fails here."""
import difflib
import os

from conftest import ROOT, load_benchmark

PAGE = os.path.join(ROOT, "docs", "configuration.md")
COMMAND = ".venv/bin/python benchmarks/config_reference.py > docs/configuration.md"


def test_configuration_page_is_the_generated_one():
    expected = load_benchmark("config_reference").render()
    committed = open(PAGE, encoding="utf-8").read()
    diff = "".join(difflib.unified_diff(committed.splitlines(True), expected.splitlines(True),
                                        "docs/configuration.md", "generated", n=0))
    assert committed == expected, f"docs/configuration.md is stale; run `{COMMAND}`\n{diff[:4000]}"


def test_every_field_of_the_table_is_on_the_page():
    import sgmgrasp
    page = open(PAGE, encoding="utf-8").read()
    for name, (lo, hi, default) in sgmgrasp.config_fields().items():
        assert f"| `{name}` |" in page, name


def test_a_changed_bound_changes_the_page(monkeypatch):
    import sgmgrasp
    module = load_benchmark("config_reference")
    before = module.render()
    fields = sgmgrasp.config_fields()
    lo, hi, default = fields["sgm.p1"]
    fields["sgm.p1"] = (lo, hi + 1, default)
    monkeypatch.setattr(module.sgmgrasp, "config_fields", lambda: fields)
    after = module.render()
    assert before != after and f"| `sgm.p1` | int32_t | 1 | {int(hi) + 1} |" in after
