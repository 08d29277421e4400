"""The include rule of libsgmgrasp/src (docs/conventions.md, "Source layout"): the stages are
folders in the order core < scene < render < stereo < annotate, and the ABI glue (api.cpp,
context, config) sits at src/'s top, above all of them. A file includes only headers of its own
folder, core/, or a folder below its own; the top includes any. Every include of the library's
own headers names its folder ("core/rng.hpp"), so that the rule can be read off the line."""
import os
import re

from conftest import ROOT

SRC = os.path.join(ROOT, "libsgmgrasp", "src")
STAGES = ("core", "scene", "render", "stereo", "annotate")
TOP = len(STAGES)                      # the rank of src/'s top: above every stage
PUBLIC = {"sgmgrasp.h"}                # libsgmgrasp/include: any file may include it
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)


def rank(folder):
    return TOP if folder == "" else STAGES.index(folder)


def violations(src):
    """Each include under `src` that breaks the rule, as 'file: #include "x" (why)'."""
    found = []
    for folder, subfolders, names in os.walk(src):
        subfolders.sort()
        here = os.path.relpath(folder, src).replace(os.sep, "/")
        here = "" if here == "." else here
        if "/" in here or (here and here not in STAGES):
            found.append(f"{here}/: not a stage folder (one of {', '.join(STAGES)}, one level deep)")
            continue
        for name in sorted(names):
            if not name.endswith((".cpp", ".hpp", ".h")):
                continue
            path = os.path.join(folder, name)
            rel = f"{here}/{name}" if here else name
            with open(path, encoding="utf-8") as f:
                text = f.read()
            for target in INCLUDE.findall(text):
                line = f'{rel}: #include "{target}"'
                if target in PUBLIC:
                    continue
                if not os.path.isfile(os.path.join(src, target)):
                    found.append(f"{line} (no such file under libsgmgrasp/src: name its folder)")
                    continue
                to = target.rsplit("/", 1)[0] if "/" in target else ""
                if to not in STAGES and to != "":
                    found.append(f"{line} ({to}/ is not a stage folder)")
                elif rank(to) > rank(here):
                    found.append(f"{line} ({to or 'the top'} is above {here or 'the top'}; "
                                 f"the order is {' < '.join(STAGES)} < top)")
    return found


def test_every_include_under_src_keeps_the_stage_order():
    found = violations(SRC)
    assert not found, "includes that break the rule of docs/conventions.md:\n" + "\n".join(found)


def test_the_stage_folders_are_the_ones_the_rule_orders():
    folders = sorted(d for d in os.listdir(SRC) if os.path.isdir(os.path.join(SRC, d)))
    assert folders == sorted(STAGES)
    top = sorted(f for f in os.listdir(SRC) if os.path.isfile(os.path.join(SRC, f)))
    assert {os.path.splitext(f)[0] for f in top} == {"api", "config", "context"}, top


def test_the_check_finds_an_upward_include_a_bare_name_and_a_stray_folder(tmp_path):
    """The checker itself, on a small tree: it must flag each kind of violation it knows."""
    def write(rel, text=""):
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    write("core/rng.hpp")
    write("render/render.hpp")
    write("scene/scene.hpp", '#include "core/rng.hpp"\n#include "sgmgrasp.h"\n')
    write("core/isa.hpp", '#include "render/render.hpp"\n')     # core above nothing
    write("scene/physics.hpp", '#include "context.hpp"\n')       # the top from a stage
    write("stereo/sgm.hpp", '#include "rng.hpp"\n')               # no folder named
    write("context.hpp", '#include "render/render.hpp"\n#include "scene/scene.hpp"\n')
    write("geometry/bvh.hpp")                                     # not in the order
    found = violations(str(tmp_path))
    assert len(found) == 4, found
    assert any(f.startswith('core/isa.hpp: #include "render/render.hpp"') for f in found), found
    assert any(f.startswith('scene/physics.hpp: #include "context.hpp"') for f in found), found
    assert any(f.startswith('stereo/sgm.hpp: #include "rng.hpp"') for f in found), found
    assert any(f.startswith("geometry/") for f in found), found
