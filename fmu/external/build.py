"""Build the hand-written C source FMUs of this directory (``Tower``, ``PitchController``).

Each FMU lives here as an FMI 2.0 *source* FMU directory::

    <name>/modelDescription.xml    CoSimulation element lists <SourceFiles><File name="<name>.c"/>
    <name>/sources/<name>.c        the model; includes "fmi2Functions.h" and the model-independent slave
                                   code of common/ (fmi2_slave_types.h, fmi2_slave_functions.h: the fmi2
                                   functions), which the build copies into the FMU's sources/

This is the layout fmpy's build support expects: ``fmpy.build.build_platform_binary(unzipdir)``
reads the first source file set of the model description (for FMI 2.0, ``CoSimulation/SourceFiles``),
compiles ``unzipdir/sources/<file>`` with CMake (the project ``fmpy/c-code/CMakeLists.txt``, whose own
directory holds the FMI 2.0 headers and is on the include path) into
``unzipdir/binaries/<fmpy.platform>/<modelIdentifier>.so`` ("linux64" here), and
``fmpy.util.create_zip_archive(fmu, unzipdir)`` zips the tree (this is what ``fmpy compile`` does).

``build_external(name, out_dir)`` does exactly that with gcc (CMake's C compiler), linking libm
explicitly (``CMAKE_C_STANDARD_LIBRARIES=-lm``: hosts that are not linked against libm, such as
``fmu/host/fmi2_host.c``, could not otherwise load the binary). Without CMake, or with an fmpy that
has no ``fmpy.build``, it calls gcc directly with the same sources, headers and output path.

``make_source_fmu(name, out_dir)`` zips the directory alone (a source-only FMU).

Usage:  python fmu/external/build.py [OUT_DIR]     (builds both into OUT_DIR, default: current dir)
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
NAMES = ("Tower", "PitchController")


def source_dir(name: str) -> Path:
    """The source FMU directory of ``name``."""
    d = HERE / name
    if not (d / "modelDescription.xml").is_file():
        raise ValueError(f"no source FMU {name!r} in {HERE} (known: {', '.join(NAMES)})")
    return d


def fmpy_header_dir() -> Path:
    """fmpy's directory of the FMI headers (fmi2Functions.h, ...)."""
    import fmpy

    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise FileNotFoundError(f"FMI 2.0 headers not found in {d}")
    return d


def _zip(fmu_path: Path, tree: Path) -> None:
    from fmpy.util import create_zip_archive

    fmu_path.parent.mkdir(parents=True, exist_ok=True)
    if fmu_path.exists():
        fmu_path.unlink()
    create_zip_archive(str(fmu_path), str(tree))


COMMON = HERE / "common"  # the model-independent FMI 2.0 slave code that every FMU's source file includes


def _copy_tree(name: str, dest: Path) -> None:
    """The source FMU directory of ``name`` with the common slave files in its sources/ (the FMU is
    self-contained: its model's file includes them)."""
    shutil.copytree(source_dir(name), dest, ignore=shutil.ignore_patterns("__pycache__", "*.o", "*.so"))
    for f in sorted(COMMON.glob("*.h")):
        shutil.copy2(f, dest / "sources" / f.name)


def make_source_fmu(name: str, out_dir: str | os.PathLike) -> Path:
    """Zip the source FMU directory ``name`` into ``out_dir/<name>-source.fmu`` (no binary)."""
    out = Path(out_dir) / f"{name}-source.fmu"
    with tempfile.TemporaryDirectory(prefix=f"{name}_src_") as tmp:
        tree = Path(tmp) / name
        _copy_tree(name, tree)
        _zip(out, tree)
    return out


def _model_identifier(tree: Path) -> str:
    from fmpy import read_model_description

    md = read_model_description(str(tree / "modelDescription.xml"), validate=False)
    return md.coSimulation.modelIdentifier


def _compile_with_gcc(tree: Path, cc: str = "gcc") -> None:
    """Fallback: compile the sources directly (same layout as fmpy's CMake project)."""
    import fmpy
    from fmpy import read_model_description

    md = read_model_description(str(tree / "modelDescription.xml"), validate=False)
    files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    target = tree / "binaries" / fmpy.platform / (md.coSimulation.modelIdentifier + fmpy.sharedLibraryExtension)
    target.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, "-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror",
           "-I", str(fmpy_header_dir()), "-I", str(tree / "sources"),
           *[str(tree / "sources" / f) for f in files], "-o", str(target), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)


def build_external(name: str, out_dir: str | os.PathLike, *, use_cmake: bool | None = None) -> Path:
    """Build ``out_dir/<name>.fmu``: the source FMU plus its compiled platform binary.

    ``use_cmake``: None (default) uses fmpy's CMake build support when ``cmake`` and
    ``fmpy.build`` are available, else gcc directly; True / False forces one of them.
    Returns the path of the .fmu. Raises ``RuntimeError`` (CMake) or
    ``subprocess.CalledProcessError`` (gcc) on compiler errors; warnings are errors.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu_path = out_dir / f"{name}.fmu"
    try:
        from fmpy.build import build_platform_binary
    except ImportError:  # fmpy without build support
        build_platform_binary = None
    if use_cmake is None:
        use_cmake = build_platform_binary is not None and shutil.which("cmake") is not None
    with tempfile.TemporaryDirectory(prefix=f"{name}_build_") as tmp:
        tree = Path(tmp) / name
        _copy_tree(name, tree)
        if use_cmake:
            if build_platform_binary is None:
                raise RuntimeError("fmpy.build is not available in this fmpy version")
            cmake_build = Path(tmp) / "cmake-build"
            cmake_build.mkdir()
            env_cc = os.environ.get("CC")
            options = {"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm",
                       "CMAKE_COMPILE_WARNING_AS_ERROR:BOOL": "ON"}
            if env_cc is None and shutil.which("gcc"):
                options["CMAKE_C_COMPILER:FILEPATH"] = shutil.which("gcc")
            # fmpy's CMake build prints CMake's progress; keep it off our stdout
            # (pytest captures it anyway) by running it in a child process.
            code = (
                "import sys; from fmpy.build import build_platform_binary as b; "
                "b(unzipdir=sys.argv[1], build_dir=sys.argv[2], all_warnings=True, "
                "cmake_options=dict(zip(sys.argv[3::2], sys.argv[4::2])))"
            )
            args = [sys.executable, "-c", code, str(tree), str(cmake_build)]
            for k, v in options.items():
                args += [k, v]
            proc = subprocess.run(args, capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"building {name} with fmpy/CMake failed (exit {proc.returncode}):\n"
                                   f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
        else:
            _compile_with_gcc(tree)
        _zip(fmu_path, tree)
    return fmu_path


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path.cwd()
    for name in NAMES:
        print(build_external(name, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
