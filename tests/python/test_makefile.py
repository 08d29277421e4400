"""The Makefile on a fresh machine, and the tree `make install` writes.

A fresh machine has none of the Debian packages, so `pkg-config` knows nothing until `make`'s own
install step has run. The first test recreates that: fake `dpkg-query`, `apt-get` and
`pkg-config` on PATH report nothing installed until `apt-get install` writes a marker file, and
a fake compiler records its command lines. Every compile line of that first `make lib` must carry
the Eigen and OpenCV include flags; a Makefile that reads the flags while it is parsed fails it.
"""
import os
import shutil
import stat
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _script(path, body):
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)


def _real(tool):
    found = shutil.which(tool)
    if found is None:
        pytest.skip(f"{tool} not installed")
    return found


def _fresh_machine_tools(tmp_path):
    """A bin/ of fakes in front of PATH, and (marker, compile log) paths."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    marker = tmp_path / "packages-installed"
    log = tmp_path / "compile.log"
    real_pkg_config, real_dpkg_query = _real("pkg-config"), _real("dpkg-query")
    _script(bin_dir / "pkg-config",
            f'[ -e "{marker}" ] && exec "{real_pkg_config}" "$@"\nexit 1\n')
    _script(bin_dir / "dpkg-query",
            f'[ -e "{marker}" ] && exec "{real_dpkg_query}" "$@"\nexit 1\n')
    _script(bin_dir / "apt-get",
            f'case "$*" in *install*) touch "{marker}";; esac\nexit 0\n')
    _script(bin_dir / "sudo", 'exec "$@"\n')
    # The compiler: logs its arguments and creates the file named after -o.
    _script(bin_dir / "fake-cxx",
            f'echo "$*" >> "{log}"\n'
            'while [ $# -gt 0 ]; do [ "$1" = -o ] && { : > "$2"; }; shift; done\n')
    return bin_dir, marker, log


def test_first_make_on_a_machine_without_packages_compiles_with_their_flags(tmp_path):
    bin_dir, marker, log = _fresh_machine_tools(tmp_path)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    result = subprocess.run(
        ["make", "-C", ROOT, "--no-print-directory", f"BUILD={tmp_path / 'build'}",
         f"CXX={bin_dir / 'fake-cxx'}", "lib"],
        env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert marker.exists(), "make lib did not install the missing packages"
    lines = [line.split() for line in log.read_text().splitlines()]
    compiles = [" ".join(words) for words in lines if "-c" in words]
    assert len(compiles) == len([f for _, _, files in os.walk(os.path.join(ROOT, "libsgmgrasp", "src"))
                                 for f in files if f.endswith(".cpp")])
    for line in compiles:
        assert "-I/usr/include/eigen3" in line, line
        assert "-I/usr/include/opencv4" in line, line
    links = [" ".join(words) for words in lines if "-shared" in words]
    assert links and all("-lembree3" in line and "-lode" in line for line in links)


def test_installed_pkg_config_file_locates_the_installed_tree(tmp_path):
    """`make install PREFIX=... DESTDIR=...` then a C consumer built from the installed .pc only."""
    destdir, prefix = tmp_path / "stage", "/opt/sgg"
    result = subprocess.run(["make", "-C", ROOT, "--no-print-directory", f"PREFIX={prefix}",
                             f"DESTDIR={destdir}", "install"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    pc = (destdir / "opt/sgg/lib/pkgconfig/sgmgrasp.pc").read_text()
    assert "prefix=/opt/sgg" in pc and "libdir=/opt/sgg/lib" in pc, pc
    env = dict(os.environ, PKG_CONFIG_PATH=str(destdir / "opt/sgg/lib/pkgconfig"),
               PKG_CONFIG_SYSROOT_DIR=str(destdir), PKG_CONFIG_LIBDIR="")
    flags = subprocess.run(["pkg-config", "--cflags", "--libs", "sgmgrasp"], env=env,
                           capture_output=True, text=True, check=True).stdout.split()
    assert f"-I{destdir}/opt/sgg/include" in flags, flags
    consumer = tmp_path / "consumer"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", os.path.join(ROOT, "tests/c/test_api.c"),
                    *flags, f"-Wl,-rpath,{destdir}/opt/sgg/lib", "-o", str(consumer)],
                   check=True, timeout=120)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    run = subprocess.run([str(consumer), str(scratch)], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
