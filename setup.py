"""setuptools glue of `pip install .` (the metadata is in pyproject.toml).

One build path: libsgmgrasp is built by the Makefile (`make lib`), the cffi extension by cffi's
setuptools hook from pybind/build_sgmgrasp.py. build_ext runs `make lib`, builds the extension
against build/libsgmgrasp.so, and puts a copy of build/libsgmgrasp.so.<major> beside it, where
the extension's `$ORIGIN` rpath finds it: into the wheel (debug info stripped), and for
`pip install -e .` into pybind/sgmgrasp/.

Environment:
  SGMGRASP_MAKE_JOBS   parallel jobs of `make lib` (default: the number of CPUs)
  SGMGRASP_APT=1       let `make` install missing Debian packages (apt-get, sudo when not root);
                       by default a missing package stops the build with the list to install
"""
import os
import re
import shutil
import subprocess

from setuptools import setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))
HEADER = os.path.join(ROOT, "libsgmgrasp", "include", "sgmgrasp.h")
MAKE_BUILD = os.path.join(ROOT, "build")          # the Makefile's BUILD; build_sgmgrasp.py links there
EXTENSION = "sgmgrasp._sgmgrasp_cffi"


def version():
    with open(HEADER, encoding="utf-8") as handle:
        return re.search(r'#define SGG_VERSION_STRING "([^"]+)"', handle.read()).group(1)


SONAME = "libsgmgrasp.so." + version().split(".")[0]


def replace_file(src, dst, strip=False):
    """Copy src to dst by rename: a process that has dst loaded keeps its mapping intact
    (rewriting a loaded shared object in place crashes it)."""
    tmp = f"{dst}.tmp{os.getpid()}"
    shutil.copyfile(src, tmp)
    shutil.copymode(src, tmp)
    if strip and shutil.which("strip"):
        subprocess.run(["strip", "--strip-debug", tmp], check=True)
    os.replace(tmp, dst)


class BuildExt(build_ext):
    def run(self):
        self.make_library()
        super().run()               # cffi's hook has generated the C source by now
        self.place_library()

    def make_library(self):
        env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL")}
        jobs = os.environ.get("SGMGRASP_MAKE_JOBS") or str(os.cpu_count() or 1)
        command = ["make", "-C", ROOT, "--no-print-directory", f"-j{jobs}", "BUILD=build", "lib"]
        if os.environ.get("SGMGRASP_APT") != "1":
            command.append("DEPS_INSTALL=0")
        print(" ".join(command), flush=True)
        subprocess.run(command, check=True, env=env)

    def place_library(self):
        library = os.path.realpath(os.path.join(MAKE_BUILD, SONAME))
        built = os.path.dirname(os.path.join(self.build_lib, self.get_ext_filename(EXTENSION)))
        os.makedirs(built, exist_ok=True)
        replace_file(library, os.path.join(built, SONAME), strip=True)
        if self.inplace:            # pip install -e .: the package folder is the source folder
            package = self.get_finalized_command("build_py").get_package_dir("sgmgrasp")
            replace_file(library, os.path.join(package, SONAME))
            current = os.path.basename(self.get_ext_filename(EXTENSION))
            for name in os.listdir(package):
                # Extensions of another ABI tag import first (cpython-3xx before abi3): drop
                # them, and the other library names the old `make pybind` copied there.
                stale = (name.startswith("_sgmgrasp_cffi.") and name.endswith(".so") and name != current)
                if stale or name in ("libsgmgrasp.so", f"libsgmgrasp.so.{version()}"):
                    os.unlink(os.path.join(package, name))

    def copy_file(self, infile, outfile, *args, **kwargs):
        """The in-place copy of the extension, also by rename (see replace_file)."""
        if os.path.isdir(outfile):
            outfile = os.path.join(outfile, os.path.basename(infile))
        replace_file(infile, outfile)
        return outfile, True


setup(
    version=version(),
    cffi_modules=["pybind/build_sgmgrasp.py:ffibuilder"],
    cmdclass={"build_ext": BuildExt},
    # setuptools' own scratch space, out of the way of the Makefile's build/obj etc.
    options={"build": {"build_base": os.path.join("build", "python")},
             # The extension uses the stable ABI (cffi sets Py_LIMITED_API): one wheel for CPython >= 3.10.
             "bdist_wheel": {"py_limited_api": "cp310"}},
)
