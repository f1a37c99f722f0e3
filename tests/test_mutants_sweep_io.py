"""Tests written for single-line mutants of the sweep's executor
(``mgtool.study.sweep.executor``) and of the strict JSON writer
(``mgtool.util.jsonio``) that passed the rest of the suite.

Each test checks one behaviour against something worked out independently
and names in its docstring the mutant it kills (``tools/mutation_check.py``).
The executor's subset runs with ``-k "not kill_midway and not dask"``: no test
name here may contain either."""
import socket

import pytest

from mgtool.errors import ParameterError, SearchError


# ------------------------------------------------------------------ connect_dask: the address and timeout checks
def _closed_port():
    """A local port nobody listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_connect_timeout_error_names_the_function_then_the_argument():
    """``connect_dask: timeout = 0 is not allowed``; the range (0, 3600] s holds at both ends: 0.5 s and
    3600 s are accepted (the closed port is then refused at once), 3600.5 s is not (mutants: the first
    two arguments of ``checks.number`` swapped, which wrote ``timeout: connect_dask = 0``; ``lo=0`` ->
    ``lo=1``; ``hi=3600`` -> ``3601``)."""
    pytest.importorskip("distributed")
    from mgtool.study.sweep.executor import connect_dask
    with pytest.raises(ParameterError, match=r"^connect_dask: timeout = 0 is not allowed"):
        connect_dask("dask://127.0.0.1:8786", timeout=0)
    with pytest.raises(ParameterError, match=r"timeout = 3600.5 is not allowed: give a finite number in "
                                             r"\(0, 3600\] s"):
        connect_dask("dask://127.0.0.1:8786", timeout=3600.5)
    port = _closed_port()
    for ok in (0.5, 3600.0):
        with pytest.raises(SearchError, match="cannot reach the Dask scheduler"):
            connect_dask(f"dask://127.0.0.1:{port}", timeout=ok)


@pytest.mark.parametrize("port", [1, 65535])
def test_the_scheduler_ports_at_both_ends_of_the_range_are_accepted(port):
    """Ports 1 and 65535 are valid TCP ports: the address is accepted and probed (nobody listens on them
    here: a SearchError naming the refused connection), where 0 and 65536 are refused as bad input
    (mutant: ``0 < int(port) < 65536`` -> ``1 < int(port) ...``, which refused port 1)."""
    pytest.importorskip("distributed")
    from mgtool.study.sweep.executor import connect_dask
    with socket.socket() as s:  # skip if something happens to listen there
        if s.connect_ex(("127.0.0.1", port)) == 0:
            pytest.skip(f"port {port} is in use on this machine")
    with pytest.raises(SearchError, match=f"cannot reach the Dask scheduler .* at 127.0.0.1:{port} "
                                          f"\\(ConnectionRefusedError"):
        connect_dask(f"dask://127.0.0.1:{port}", timeout=2.0)
    for bad in (0, 65536):
        with pytest.raises(ParameterError, match="port 1..65535"):
            connect_dask(f"dask://127.0.0.1:{bad}", timeout=2.0)


def test_a_refused_connection_is_named_as_refused_not_as_no_answer():
    """A closed port answers at once with a refusal: the message names it (``ConnectionRefusedError:
    Connection refused``), ``no answer`` is kept for a timeout (mutant: ``not isinstance(e, TimeoutError)``
    negation dropped, which called every refusal 'no answer')."""
    pytest.importorskip("distributed")
    from mgtool.study.sweep.executor import connect_dask
    port = _closed_port()
    with pytest.raises(SearchError) as e:
        connect_dask(f"dask://127.0.0.1:{port}", timeout=2.0)
    assert "ConnectionRefusedError: Connection refused" in str(e.value) and "no answer" not in str(e.value)


# ------------------------------------------------------------------ run_sweep: how many local processes
class _PoolMade(Exception):
    pass


@pytest.fixture
def pool_size(monkeypatch, tmp_path):
    """``pool_size(executor, workers, cpus)``: the ``max_workers`` run_sweep gives its process pool for a
    list of 3 points (3 tasks), with ``os.cpu_count()`` returning ``cpus``; the pool is a stub that
    records it and stops the sweep before any point is computed."""
    pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    import mgtool.study.sweep.executor as ex
    from mgtool.study.sweep import Study, run_sweep
    made = []

    class Pool:
        def __init__(self, max_workers, *a, **kw):
            made.append(max_workers)
            raise _PoolMade

    monkeypatch.setattr(ex, "ProcessPoolExecutor", Pool)
    st = Study("paper_4dof", {}, names=("J_l",), points=((1e-3,), (2e-3,), (3e-3,)), compute=("steady",))
    count = iter(range(100))

    def size(executor="local", workers=None, cpus=8):
        monkeypatch.setattr(ex.os, "cpu_count", lambda: cpus)
        with pytest.raises(_PoolMade):
            run_sweep(st, tmp_path / f"s{next(count)}.nc", executor=executor, workers=workers, progress=False)
        return made[-1]
    return size


def test_local_worker_count(pool_size):
    """The documented default, min(2, CPU count) processes, 1 when the count is unknown
    (``os.cpu_count()`` is None); ``workers`` and ``local:N`` as given (each at most the 3 tasks)
    (mutants: ``os.cpu_count() or 1`` -> ``or 2``; ``workers or min(...)`` -> ``and``; ``split(":", 1)[1]``
    -> ``[2]``)."""
    assert pool_size(cpus=8) == 2
    assert pool_size(cpus=1) == 1
    assert pool_size(cpus=None) == 1
    assert pool_size(workers=3) == 3
    assert pool_size(workers=1, cpus=None) == 1
    assert pool_size("local:3") == 3
    assert pool_size("local:1", cpus=None) == 1
