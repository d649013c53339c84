"""Stage 5 — compile generated C into a shared library, cached by content.

The cache key is the sha256 of the C source, the compiler's identity
(path and ``--version`` text), the flags and the instruction set they target,
so a changed source, compiler, flag set or CPU never reuses a stale library,
and an unchanged one is built once.

The libraries are built for the machine that runs them (``-march=native``
where the compiler takes it): the box's RK4 step takes 4.1 µs instead of
6.5 µs at the compiler's default target (``benchmarks/profile_step.py``).
``-ffp-contract=off``
keeps every operation rounded as written: fused multiply-adds would save
another tenth but round differently on CPUs with and without them, and
the compiled code would no longer agree bit for bit with CasADi's own
evaluation of the same graph (the no-compiler back end) — results would
depend on the machine.  ``CRANEGEN_PORTABLE=1`` builds for the compiler's
default target instead, for a cache shared by different machines.

Builds take an exclusive file lock per key and publish the library with an
atomic rename, so two processes importing at once neither corrupt the cache
nor compile twice.  Beside each library a ``.sha256`` file records its hash:
a cached library whose bytes no longer match (truncated, overwritten) is
rebuilt before anything loads it — loading a truncated shared object can
kill the process with SIGBUS, which no ``except`` clause catches.

The cache lives in ``$CRANEGEN_CACHE``, else ``$XDG_CACHE_HOME/cranegen``,
else ``~/.cache/cranegen``.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

CFLAGS = ("-O2", "-fPIC", "-shared", "-fno-math-errno", "-ffp-contract=off")
NATIVE = "-march=native"


class CompilerUnavailable(RuntimeError):
    """No working C compiler was found."""


def cache_dir() -> Path:
    if os.environ.get("CRANEGEN_CACHE"):
        return Path(os.environ["CRANEGEN_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cranegen"


@functools.lru_cache(maxsize=None)
def find_compiler() -> tuple[str, str]:
    """The C compiler (``$CC``, else cc, gcc, clang) and its version text."""
    candidates = shlex.split(os.environ["CC"]) if os.environ.get("CC") else None
    names = [candidates] if candidates else [["cc"], ["gcc"], ["clang"]]
    for cmd in names:
        exe = shutil.which(cmd[0])
        if not exe:
            continue
        try:
            out = subprocess.run([exe, *cmd[1:], "--version"], capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.SubprocessError):
            continue
        if out.returncode == 0:
            return " ".join([exe, *cmd[1:]]), out.stdout.strip()
    raise CompilerUnavailable("no C compiler found (tried $CC, cc, gcc, clang)")


@functools.lru_cache(maxsize=None)
def compile_flags() -> tuple[tuple[str, ...], str]:
    """The flags of every build and the instruction set they target.

    The target is the compiler's predefined macros under those flags
    (``-dM -E``: ``__AVX2__``, ``__FMA__``, … name the CPU's features), so a
    library built for one CPU is never loaded on another.  Without
    ``CRANEGEN_PORTABLE`` the flags add ``-march=native`` if the compiler
    accepts it.
    """
    compiler, _version = find_compiler()
    candidates = [CFLAGS] if os.environ.get("CRANEGEN_PORTABLE") else [(*CFLAGS, NATIVE), CFLAGS]
    for flags in candidates:
        probe = [f for f in flags if f != "-shared"]
        try:
            out = subprocess.run([*shlex.split(compiler), *probe, "-dM", "-E", "-x", "c", os.devnull],
                                 capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.SubprocessError):
            continue
        if out.returncode == 0:
            return flags, "\n".join(sorted(out.stdout.splitlines()))
    return CFLAGS, ""


def cache_key(source: bytes, compiler: str, version: str, flags=CFLAGS, target: str = "") -> str:
    h = hashlib.sha256()
    for part in (source, compiler.encode(), version.encode(), " ".join(flags).encode(), target.encode()):
        h.update(hashlib.sha256(part).digest())
    return h.hexdigest()


#: optimisation levels: "-O2" for code in the RK4 loop; "-O0" for functions a run calls a few
#: times (statics, inspection), which then compile in a fifth of the time (box_inspect.c:
#: 1.0 s against 5.3 s) and give the same numbers bit for bit (no contraction, operations in
#: the order written, the same libm calls)
OPTIMIZATION_LEVELS = ("-O2", "-O0")


def unit_flags(optimization: str = "-O2") -> tuple[str, ...]:
    """:func:`compile_flags` with the optimisation level ``optimization``."""
    if optimization not in OPTIMIZATION_LEVELS:
        raise ValueError(f"optimization {optimization!r}: allowed {', '.join(OPTIMIZATION_LEVELS)}")
    return tuple(optimization if f == "-O2" else f for f in compile_flags()[0])


def library_name(c_file: Path, optimization: str = "-O2", compiler: str | None = None) -> str:
    """The cache's file name of ``c_file``'s library: its stem and cache key.

    ``compiler``: the identity to key by, if not the one :func:`find_compiler`
    finds (a wrapper ``$CC`` that runs it, whose version text is the same).
    """
    found, version = find_compiler()
    key = cache_key(c_file.read_bytes(), compiler or found, version, unit_flags(optimization), compile_flags()[1])
    return f"{c_file.stem}-{key[:24]}.so"


def library_path(c_file: Path, optimization: str = "-O2") -> Path:
    """Where the compiled library of ``c_file`` is (or will be) cached."""
    return cache_dir() / library_name(c_file, optimization)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _intact(target: Path) -> bool:
    """True if ``target`` exists and matches the hash recorded when it was built."""
    stamp = target.with_suffix(".sha256")
    try:
        return target.is_file() and stamp.read_text().strip() == _digest(target)
    except OSError:
        return False


def compile_library(c_file: Path, force: bool = False, optimization: str = "-O2") -> Path:
    """Compile ``c_file`` at ``optimization`` unless its library is cached; return the library path.

    ``force`` rebuilds even when a cached file exists (used when a cached
    library turns out to be corrupt).
    """
    compiler, _version = find_compiler()
    target = library_path(c_file, optimization)
    cmd = [*shlex.split(compiler), *unit_flags(optimization), str(c_file)]

    def make(tmp: str) -> None:
        res = subprocess.run([*cmd, "-o", tmp, "-lm"], capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"compiling {c_file.name} failed ({' '.join(cmd)}):\n{res.stderr[-4000:]}")

    return _build_locked(target, make, force)


def _build_locked(target: Path, make, force: bool = False) -> Path:
    """``make(tmp)`` writes the library at the path ``tmp``; published at ``target`` with its hash stamp.

    The lock and the atomic publication of the module docstring; a cached intact ``target`` is
    returned as it is unless ``force``.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    lock_path = target.with_suffix(".lock")
    if not force and _intact(target):
        return target
    with open(lock_path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another process may be building the same key
        if not force and _intact(target):
            return target
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=".so")
        os.close(fd)
        try:
            make(tmp)
            stamp_tmp = tmp + ".sha256"
            with open(stamp_tmp, "w") as fh:
                fh.write(_digest(Path(tmp)) + "\n")
            # publish the stamp first: a reader that sees the new library sees its stamp too
            os.replace(stamp_tmp, target.with_suffix(".sha256"))
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return target


def compile_bundle(files: dict[str, bytes], stem: str, optimizations: dict[str, str] | None = None,
                   portable: bool = True) -> Path:
    """One shared library of several C sources (and the headers they include), cached by content.

    Parameters
    ----------
    files : file name -> its bytes; every ``.c`` is a translation unit, the rest (headers) are only
        included by them
    stem : the library's name in the cache (``<stem>-<key>.so``)
    optimizations : ``.c`` name -> ``"-O2"`` or ``"-O0"`` (default ``-O2``)
    portable : build for the compiler's default target, not ``-march=native`` (a library that is
        shipped, e.g. in an FMU, runs on other machines of the platform; the numbers are the same
        either way, ``-ffp-contract=off``)

    The units are compiled in parallel in a scratch folder, by their bare names and with that folder
    as the working directory, then linked: no path of this machine enters the library (the same
    sources give the same bytes wherever they are built).
    """
    compiler, version = find_compiler()
    levels = optimizations or {}
    base = CFLAGS if portable else compile_flags()[0]
    target_text = "" if portable else compile_flags()[1]
    flags = {n: tuple(levels.get(n, "-O2") if f == "-O2" else f for f in base if f != "-shared")
             for n in sorted(files) if n.endswith(".c")}
    listing = b"".join(hashlib.sha256(n.encode()).digest() + hashlib.sha256(files[n]).digest() for n in sorted(files))
    key = cache_key(listing, compiler, version, tuple(" ".join(flags[n]) for n in flags), target_text)
    target = cache_dir() / f"{stem}-{key[:24]}.so"

    def make(tmp: str) -> None:
        with tempfile.TemporaryDirectory(prefix="cranegen-bundle-") as work:
            for name, data in files.items():
                Path(work, name).write_bytes(data)

            def unit(name: str) -> str:
                cmd = [*shlex.split(compiler), *flags[name], "-c", name, "-o", name[:-2] + ".o"]
                res = subprocess.run(cmd, capture_output=True, text=True, cwd=work)
                if res.returncode != 0:
                    raise RuntimeError(f"compiling {name} failed ({' '.join(cmd)}):\n{res.stderr[-4000:]}")
                return name[:-2] + ".o"

            with ThreadPoolExecutor(max_workers=max(1, min(len(flags), os.cpu_count() or 1))) as pool:
                objects = list(pool.map(unit, flags))
            cmd = [*shlex.split(compiler), "-shared", "-o", "bundle.so", *objects, "-lm"]
            res = subprocess.run(cmd, capture_output=True, text=True, cwd=work)
            if res.returncode != 0:
                raise RuntimeError(f"linking {stem} failed ({' '.join(cmd)}):\n{res.stderr[-4000:]}")
            shutil.copyfile(Path(work, "bundle.so"), tmp)

    return _build_locked(target, make)


def compile_libraries(c_files: list[Path], optimizations: list[str] | None = None) -> list[Path]:
    """:func:`compile_library` of several sources at once, one compiler process each (in parallel)."""
    levels = optimizations or ["-O2"] * len(c_files)
    if len(c_files) <= 1:
        return [compile_library(f, optimization=o) for f, o in zip(c_files, levels)]
    find_compiler()  # a missing compiler is one error, raised here
    with ThreadPoolExecutor(max_workers=len(c_files)) as pool:
        return list(pool.map(lambda fo: compile_library(fo[0], optimization=fo[1]), zip(c_files, levels)))
