"""cffi builder for the sgmgrasp binding (API mode, out-of-line).

The cdef is the public header itself, minus its preprocessor and export
machinery, so a signature that drifts from the header fails at compile time.
Used through cffi's setuptools hook (`cffi_modules` in setup.py), by `pip
install .`, `pip install -e .`, `python -m build` and `make pybind` alike:
setup.py runs `make lib` first, the extension links against build/libsgmgrasp.so,
and setup.py copies libsgmgrasp.so.<major> beside the extension, where its
$ORIGIN rpath finds it.
"""
import os
import re

from cffi import FFI

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
INCLUDE = os.path.join(ROOT, "libsgmgrasp", "include")
BUILD = os.path.join(ROOT, "build")


def header_cdef(path):
    text = open(path, encoding="utf-8").read()
    # Keep only the declarations between the extern "C" guards.
    body = text.split('extern "C" {\n#endif', 1)[1].rsplit("#ifdef __cplusplus\n}", 1)[0]
    lines = []
    for line in text.splitlines():
        # Plain integer constants are the only macros cffi needs.
        m = re.match(r"#define (SGG_\w+) (\d+)$", line)
        if m:
            lines.append(f"#define {m.group(1)} {m.group(2)}")
    for line in body.splitlines():
        if line.startswith("#") or line.strip() == "SGG_API":
            continue
        lines.append(line)
    return "\n".join(lines)


ffibuilder = FFI()
ffibuilder.cdef(header_cdef(os.path.join(INCLUDE, "sgmgrasp.h")))
ffibuilder.set_source(
    "sgmgrasp._sgmgrasp_cffi",
    '#include "sgmgrasp.h"',
    libraries=["sgmgrasp"],
    include_dirs=[INCLUDE],
    library_dirs=[BUILD],
    extra_link_args=["-Wl,-rpath,$ORIGIN"],
)
