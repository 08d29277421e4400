"""docs/training.md's list of what each recipe changes from `paper` is what
benchmarks/recipe_changes.py writes from the recipes' ``changes``: a change edited in
torch_data/recipes.py without regenerating the page, or edited on the page, fails here."""
import dataclasses
import difflib

from conftest import load_benchmark

COMMAND = ".venv/bin/python benchmarks/recipe_changes.py"


def test_the_recipes_list_on_the_page_is_the_generated_one():
    module = load_benchmark("recipe_changes")
    committed = module.page_block(open(module.PAGE, encoding="utf-8").read())
    expected = module.render()
    diff = "".join(difflib.unified_diff(committed.splitlines(True), expected.splitlines(True),
                                        "docs/training.md", "generated", n=0))
    assert committed == expected, f"docs/training.md's recipe list is stale; run `{COMMAND}`\n{diff}"


def test_every_change_of_every_recipe_is_listed_and_an_edit_shows():
    module = load_benchmark("recipe_changes")
    block = module.render()
    changed = [recipe for recipe in module.RECIPES.values() if recipe.changes]
    assert changed, "no recipe lists its changes"
    for recipe in changed:
        for number, change in enumerate(recipe.changes, 1):
            assert f"\n{number}. {change}\n" in block, (recipe.name, change)
    edited = dict(module.RECIPES)
    first = changed[0]
    edited[first.name] = dataclasses.replace(first, changes=("another change",) + first.changes[1:])
    assert module.render(edited) != block and "\n1. another change\n" in module.render(edited)
