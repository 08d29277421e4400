"""Writes what each recipe changes from `paper` into docs/training.md ("Recipes"), from its
``changes`` in torch_data/recipes.py, between the page's two marker lines:

    .venv/bin/python benchmarks/recipe_changes.py

The recipe is the one place of that prose; tests/python/test_training_doc.py fails when the
page's list is not the one this writes, so the page cannot drift from the recipes."""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from torch_data.recipes import RECIPES  # noqa: E402

PAGE = os.path.join(ROOT, 'docs', 'training.md')
BEGIN = ('<!-- benchmarks/recipe_changes.py writes this list from the recipes\' changes '
         '(torch_data/recipes.py): edit them there -->')
END = '<!-- end of the list benchmarks/recipe_changes.py writes -->'


def render(recipes=RECIPES):
    """The page's block, both markers included: a numbered list per recipe with changes."""
    lines = [BEGIN]
    for recipe in recipes.values():
        if not recipe.changes:
            continue
        lines += ['', f"What `{recipe.name}` changes from `paper`:", '']
        lines += [f"{number}. {change}" for number, change in enumerate(recipe.changes, 1)]
    return '\n'.join(lines + ['', END]) + '\n'


def page_block(page):
    """The block between (and with) the markers of ``page``'s text."""
    start = page.index(BEGIN)
    return page[start:page.index(END, start) + len(END) + 1]


def main():
    with open(PAGE, encoding='utf-8') as handle:
        page = handle.read()
    with open(PAGE, 'w', encoding='utf-8') as handle:
        handle.write(page.replace(page_block(page), render()))


if __name__ == '__main__':
    main()
