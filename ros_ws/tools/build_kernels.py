#!/usr/bin/env python3
"""Build the core's kernels ahead of time (numba.pycc) for this machine; run by setup.sh.

Every kernel of ``humps_sim.core.kernels`` declared with ``export=`` is
compiled into extension modules beside it, ``_kernels_aot_<i>``, one per
compiling process (``--jobs``, default the cores), the kernels shared out
by their compile times (``humps_sim/core/compiled.py`` says how calls reach
them and why).  Each
exported function is a trampoline calling the kernel's own numba
dispatcher, so that each kernel is compiled with its own options
(fast-math or not, inlining), exactly as the JIT compiles it; the CPU
features are the JIT's, not pycc's generic ones.  numba compiles into an
empty cache folder here: a kernel loaded from numba's on-disk cache holds
object code only, which cannot be linked into the build.

    ros_ws/tools/build_kernels.py [--if-stale] [--check] [--jobs N]

--if-stale  do nothing when the build is current (the stamp matches the
            kernel source, CPU, Python, numpy and numba)
--check     print whether the build is current; exit 0 if so, 1 if not
--jobs N    compiling processes (default: HUMPS_JOBS, else the cores)
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _kernel_module():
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


# Relative compile times, measured (the half-car builds dominate): how the
# kernels are shared out between the processes.
COST = {"_lanes_any": 6, "_lanes_paper": 5, "_lanes_linear": 5, "rk4_halfcar": 5,
        "modal_head_outputs": 3, "head_outputs": 2}


def share_out(names, jobs: int) -> list[list[str]]:
    """The kernels in ``jobs`` groups of about equal compile time (largest first)."""
    groups = [[] for _ in range(max(1, jobs))]
    load = [0] * len(groups)
    for name in sorted(names, key=lambda n: (-COST.get(n, 1), n)):
        lightest = load.index(min(load))
        groups[lightest].append(name)
        load[lightest] += COST.get(name, 1)
    return [sorted(group) for group in groups if group]


def compile_part(compiled, module_globals, names, module_name: str, scratch: Path) -> Path:
    """Compile the kernels ``names`` into the extension module ``module_name`` in ``scratch``."""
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

    kernels = compiled.kernels_of(module_globals)
    jit = compiled.jit_namespace(module_globals)
    cc = CC(module_name)
    cc.output_dir = str(scratch)
    cc.target_cpu = "host"
    cc.verbose = False
    for name in names:
        kernel = kernels[name]
        for spec in kernel.export:
            compiled.parse_argument(spec)  # refuses a type the argument checks do not cover
        signature = f"void({', '.join(kernel.export)})"
        cc.export(name, signature)(_trampoline(name, len(kernel.export), jit[name]))
    cc.compile()
    built = [p for p in scratch.iterdir() if p.name.startswith(module_name + ".")]
    if len(built) != 1:
        raise RuntimeError(f"numba.pycc left {[p.name for p in built]} in {scratch}")
    return built[0]


def build(compiled, module_globals, jobs: int) -> list[Path]:
    """Compile every exported kernel, ``jobs`` processes at once; install the modules and stamp."""
    import llvmlite
    import numba

    folder, stamp_path = compiled.build_paths(module_globals)
    stem = compiled.build_name(module_globals)
    exported = sorted(name for name, kernel in compiled.kernels_of(module_globals).items()
                      if kernel.export is not None)
    groups = share_out(exported, jobs)
    with tempfile.TemporaryDirectory(prefix="humps-kernels-") as scratch:
        workers = []
        for index, group in enumerate(groups):
            part = Path(scratch) / str(index)
            part.mkdir()
            workers.append(subprocess.Popen(
                [sys.executable, __file__, "--part", f"{stem}_{index}", "--kernels",
                 ",".join(group), "--scratch", str(part)]))
        failed = [index for index, worker in enumerate(workers) if worker.wait() != 0]
        if failed:
            raise RuntimeError(f"compiling part(s) {failed} failed (above)")
        # The stamp goes first and comes back last: a process never sees a
        # stamp naming modules that are half written.
        stamp_path.unlink(missing_ok=True)
        for old in folder.glob(f"{stem}*.so"):
            old.unlink()
        installed = {}
        for index, group in enumerate(groups):
            (module,) = (Path(scratch) / str(index)).glob(f"{stem}_{index}.*")
            temporary = folder / (module.name + ".tmp")
            shutil.copyfile(module, temporary)
            os.replace(temporary, folder / module.name)
            installed[module.name] = group
    stamp = compiled.expected_stamp(module_globals)
    stamp.update(modules=installed, numba=numba.__version__, llvmlite=llvmlite.__version__,
                 kernels=exported)
    temporary = stamp_path.with_suffix(".tmp")
    temporary.write_text(json.dumps(stamp, indent=1) + "\n", encoding="utf-8")
    os.replace(temporary, stamp_path)
    return [folder / name for name in installed]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--if-stale", action="store_true", help="do nothing if current")
    parser.add_argument("--check", action="store_true", help="report only; exit 1 if stale")
    parser.add_argument("--jobs", default=None,
                        help="compiling processes (default: HUMPS_JOBS, else the cores)")
    parser.add_argument("--part", help=argparse.SUPPRESS)
    parser.add_argument("--kernels", help=argparse.SUPPRESS)
    parser.add_argument("--scratch", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    jobs, where = args.jobs, "--jobs"
    if jobs is None:
        jobs, where = os.environ.get("HUMPS_JOBS", "").strip() or (os.cpu_count() or 1), \
            "HUMPS_JOBS"
    try:
        jobs = int(jobs)
    except ValueError:
        jobs = None
    if jobs is None or jobs < 1:
        value = args.jobs if where == "--jobs" else os.environ.get("HUMPS_JOBS")
        print(f"build_kernels.py: error: {where} = {value!r} is invalid: allowed an integer "
              f">= 1", file=sys.stderr)
        return 2
    # Before numba is imported: compile everything afresh (see the module's docstring).
    scratch_cache = tempfile.mkdtemp(prefix="humps-numba-cache-")
    os.environ["NUMBA_CACHE_DIR"] = scratch_cache
    os.environ["HUMPS_KERNELS"] = "jit"
    try:
        compiled, module_globals = _kernel_module()       # imports no numba
        try:
            compiled.prepare_numba_environment()   # the SLP setting, which the stamp records
        except compiled.ParameterError as error:
            print(f"build_kernels.py: error: {error}", file=sys.stderr)
            return 2
        import numba

        if args.part:
            compile_part(compiled, module_globals, args.kernels.split(","), args.part,
                         Path(args.scratch))
            return 0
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
        print(f"kernels: compiling {count} kernels ahead of time for this CPU in "
              f"{min(jobs, count)} processes, 1-4 minutes ({reason})", flush=True)
        start = time.perf_counter()
        modules = build(compiled, module_globals, jobs)
        print(f"kernels: built {', '.join(m.name for m in modules)} in "
              f"{time.perf_counter() - start:.0f} s")
        return 0
    finally:
        shutil.rmtree(scratch_cache, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
