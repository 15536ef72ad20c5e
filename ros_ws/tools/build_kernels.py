#!/usr/bin/env python3
"""Build the core's kernels ahead of time (numba.pycc) for this machine; run by setup.sh.

Every kernel of ``humps_sim.core.kernels`` declared with ``export=`` is
compiled into one extension module beside it, ``_kernels_aot`` (see
``humps_sim/core/compiled.py`` for how calls reach it and why).  Each
exported function is a trampoline calling the kernel's own numba
dispatcher, so that each kernel is compiled with its own options
(fast-math or not, inlining), exactly as the JIT compiles it; the CPU
features are the JIT's, not pycc's generic ones.  numba compiles into an
empty cache folder here: a kernel loaded from numba's on-disk cache holds
object code only, which cannot be linked into the build.

    ros_ws/tools/build_kernels.py [--if-stale] [--check]

--if-stale  do nothing when the build is current (the stamp matches the
            kernel source, CPU, Python, numpy and numba)
--check     print whether the build is current; exit 0 if so, 1 if not
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _stamp_path_and_globals():
    # The package from the repository itself, as setup.sh runs this before
    # any environment is sourced (the workspace's install links to the same files).
    sys.path.insert(0, str(REPO / "humps_sim"))
    from humps_sim.core import compiled, kernels
    return compiled, vars(kernels)


def _current(compiled, module_globals, numba_version: str) -> tuple[bool, str]:
    current, why = compiled.build_status(module_globals)
    if not current:
        return False, why
    _, stamp_path = compiled.build_paths(module_globals)
    stamp = json.loads(stamp_path.read_text(encoding="utf-8"))
    if stamp.get("numba") != numba_version:
        return False, f"the build was made with numba {stamp.get('numba')}, this is {numba_version}"
    return True, why


def _trampoline(name: str, arity: int, dispatcher):
    """A function of ``arity`` arguments calling ``dispatcher`` (what the build exports)."""
    args = ", ".join(f"a{i}" for i in range(arity))
    namespace = {"target": dispatcher}
    exec(f"def {name}({args}):\n    target({args})\n", namespace)  # noqa: S102
    return namespace[name]


def build(compiled, module_globals) -> Path:
    import llvmlite
    import numba
    import numba.pycc.compiler as pycc_compiler
    from numba.core.codegen import AOTCPUCodegen
    from numba.pycc import CC

    # pycc's wrappers hold the GIL by default; the kernels are nogil, and the
    # core runs independent runs on threads.
    class ReleaseGilFlags(pycc_compiler.Flags):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.release_gil = True

    pycc_compiler.Flags = ReleaseGilFlags
    # pycc compiles for the CPU model's default features; the JIT for the
    # features LLVM finds on the host (a VM may hide some of the model's).
    AOTCPUCodegen._customize_tm_features = lambda self: self._get_host_cpu_features()

    folder, stamp_path = compiled.build_paths(module_globals)
    name = compiled.build_name(module_globals)
    exported = {kernel_name: kernel for kernel_name, kernel
                in compiled.kernels_of(module_globals).items() if kernel.export is not None}
    jit = compiled.jit_namespace(module_globals)
    with tempfile.TemporaryDirectory(prefix="humps-kernels-") as scratch:
        cc = CC(name)
        cc.output_dir = scratch
        cc.target_cpu = "host"
        cc.verbose = False
        for kernel_name, kernel in exported.items():
            for spec in kernel.export:
                compiled.parse_argument(spec)  # refuses a type the checks do not cover
            signature = f"void({', '.join(kernel.export)})"
            cc.export(kernel_name, signature)(
                _trampoline(kernel_name, len(kernel.export), jit[kernel_name]))
        cc.compile()
        built = [p for p in Path(scratch).iterdir() if p.name.startswith(name + ".")]
        if len(built) != 1:
            raise RuntimeError(f"numba.pycc left {[p.name for p in built]} in {scratch}")
        target = folder / built[0].name
        # Replace, never overwrite in place: a running process may have the old one mapped.
        stamp_path.unlink(missing_ok=True)
        temporary = folder / (built[0].name + ".tmp")
        shutil.copyfile(built[0], temporary)
        os.replace(temporary, target)
    stamp = compiled.expected_stamp(module_globals)
    stamp.update(module_file=target.name, numba=numba.__version__,
                 llvmlite=llvmlite.__version__, kernels=sorted(exported))
    temporary = stamp_path.with_suffix(".tmp")
    temporary.write_text(json.dumps(stamp, indent=1) + "\n", encoding="utf-8")
    os.replace(temporary, stamp_path)
    return target


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--if-stale", action="store_true", help="do nothing if current")
    parser.add_argument("--check", action="store_true", help="report only; exit 1 if stale")
    args = parser.parse_args(argv)
    # Before numba is imported: compile everything afresh (see the module's docstring).
    scratch_cache = tempfile.mkdtemp(prefix="humps-numba-cache-")
    os.environ["NUMBA_CACHE_DIR"] = scratch_cache
    os.environ["HUMPS_KERNELS"] = "jit"
    try:
        import numba

        compiled, module_globals = _stamp_path_and_globals()
        current, why = _current(compiled, module_globals, numba.__version__)
        if args.check:
            print(f"kernels: {'current' if current else 'not current'}: {why}")
            return 0 if current else 1
        if current and args.if_stale:
            print(f"kernels: up to date ({why})")
            return 0
        count = sum(1 for k in compiled.kernels_of(module_globals).values()
                    if k.export is not None)
        reason = why.replace("; run ros_ws/setup.sh", "")
        print(f"kernels: compiling {count} kernels ahead of time for this CPU, 2-4 minutes "
              f"({reason})", flush=True)
        start = time.perf_counter()
        target = build(compiled, module_globals)
        print(f"kernels: built {target.name} in {time.perf_counter() - start:.0f} s")
        return 0
    finally:
        shutil.rmtree(scratch_cache, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
