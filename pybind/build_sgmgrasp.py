"""cffi builder for the sgmgrasp binding (API mode, out-of-line).

The cdef is the public header itself, minus its preprocessor and export
machinery, so a signature that drifts from the header fails at compile time.
Run by `make pybind`; it expects build/libsgmgrasp.so beside the repo root and
a copy of it inside pybind/sgmgrasp/ (found at run time through $ORIGIN).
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
        m = re.match(r"#define (SGG_(?:VERSION_(?:MAJOR|MINOR|PATCH)|MAX_\w+)) (\d+)$", line)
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

if __name__ == "__main__":
    ffibuilder.compile(tmpdir=os.path.join(HERE, "build"), verbose=False)
    # compile() leaves the extension in tmpdir/sgmgrasp/; move it into the package.
    built = os.path.join(HERE, "build", "sgmgrasp")
    for name in os.listdir(built):
        if name.startswith("_sgmgrasp_cffi") and name.endswith(".so"):
            os.replace(os.path.join(built, name), os.path.join(HERE, "sgmgrasp", name))
