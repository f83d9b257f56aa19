"""The shared compile cache (controller.ccache): each translation unit is compiled once per
key, the key follows what is compiled (headers included) and how, not where the files lie,
and concurrent builders of one object run the compiler once. The compiler is wrapped by a
script that logs each compilation, so the counts are the compiler's own."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from controller import ccache

pytestmark = pytest.mark.skipif(ccache.shutil.which("cc") is None, reason="no C compiler")


@pytest.fixture
def cc(tmp_path, monkeypatch):
    """A compiler that appends one line per compilation (-c) to ``cc.log`` (and waits
    0.5 s, so concurrent builders overlap)."""
    log = tmp_path / "cc.log"
    wrapper = tmp_path / "cc"
    wrapper.write_text(textwrap.dedent(f"""\
        #!/bin/sh
        case " $* " in *" -c "*) echo "$*" >> {log}; sleep 0.5;; esac
        exec {ccache.shutil.which("cc")} "$@"
        """))
    wrapper.chmod(0o755)
    monkeypatch.setenv("DUET_BUILD_CACHE", str(tmp_path / "cache"))
    return str(wrapper)


def _compilations(cc: str) -> int:
    log = Path(cc).with_name("cc.log")
    return len(log.read_text().splitlines()) if log.exists() else 0


def _source(folder: Path, body: str, header: str = "#define K 2\n") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "k.h").write_text(header)
    (folder / "f.c").write_text('#include "k.h"\n' + body)
    return folder / "f.c"


def test_a_unit_is_compiled_once_wherever_its_files_lie(tmp_path, cc):
    body = "double f(double x) { return K * x; }\n"
    a = ccache.Source(_source(tmp_path / "a", body), ("-O2", "-fPIC", f"-I{tmp_path / 'a'}"))
    b = ccache.Source(_source(tmp_path / "b", body), ("-O2", "-fPIC", f"-I{tmp_path / 'b'}"))
    (oa,) = ccache.objects([a], cc)
    (ob,) = ccache.objects([b], cc)  # same text and flags, another folder: the same object
    assert oa == ob and oa.exists() and _compilations(cc) == 1
    c = ccache.Source(a.path, ("-O1", "-fPIC", f"-I{tmp_path / 'a'}"))
    assert ccache.objects([c], cc)[0] != oa and _compilations(cc) == 2  # other flags


def test_a_header_change_makes_a_new_object(tmp_path, cc):
    body = "double f(double x) { return K * x; }\n"
    src = _source(tmp_path / "a", body)
    s = ccache.Source(src, ("-fPIC", f"-I{tmp_path / 'a'}"))
    first = ccache.objects([s], cc)[0]
    (tmp_path / "a" / "k.h").write_text("#define K 3\n")
    assert ccache.objects([s], cc)[0] != first and _compilations(cc) == 2


def test_identical_units_in_one_call_compile_once_and_link(tmp_path, cc):
    body = "double f(double x) { return K * x; }\n"
    srcs = [ccache.Source(_source(tmp_path / d, body), ("-fPIC", f"-I{tmp_path / d}"))
            for d in ("a", "b", "c")]
    objs = ccache.objects(srcs, cc)
    assert len(set(objs)) == 1 and _compilations(cc) == 1
    so = ccache.link(objs[:1], tmp_path / "f.so", cc)
    import ctypes

    f = ctypes.CDLL(str(so)).f
    f.restype, f.argtypes = ctypes.c_double, [ctypes.c_double]
    assert f(1.5) == 3.0


def test_concurrent_builders_compile_an_object_once(tmp_path, cc):
    src = _source(tmp_path / "a", "double f(double x) { return K * x; }\n")
    script = (f"from pathlib import Path; from controller import ccache; "
              f"print(ccache.objects([ccache.Source(Path({str(src)!r}), ('-fPIC',), "
              f"Path({str(src.parent)!r}))], {cc!r})[0])")
    env = dict(os.environ, PYTHONPATH=str(Path(ccache.__file__).parents[1]))
    procs = [subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE,
                              text=True) for _ in range(3)]
    outs = {p.communicate()[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs)
    assert len(outs) == 1 and _compilations(cc) == 1


def test_a_compile_error_names_the_file(tmp_path, cc):
    src = _source(tmp_path / "a", "double f(double x) { return K * ; }\n")
    with pytest.raises(RuntimeError, match="compiling f.c"):
        ccache.objects([ccache.Source(src, ("-fPIC",), src.parent)], cc)
    assert not list((tmp_path / "cache" / "obj").glob("*.o"))  # nothing half-written kept
