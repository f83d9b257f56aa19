"""A unit of slow components (one, or the Gauss-Seidel group) computed in a process of its
own, as the paper's MPC ran on its own computer: the master sends a job and goes on with its
ticks; the reply is found at a later tick (:mod:`fmu.system.master`, rule (W)).

The child is spawned (a fresh interpreter, so casadi and the solvers hold no lock of the
master's) and built from a picklable spec: per member its name and a picklable callable that
returns the component set up with its parameters (e.g. a run plan's ``build``), and the
connections between members (source, output, target, input). It keeps its components'
states for the whole run. Messages, over one pipe, with float64 arrays pickled bit for bit:

    master -> child   ("step", job, t, h, {member: inputs})   ("stop",)
    child -> master   ("ready",)   ("done", job, {member: outputs}, wall_start, wall_end)
                      ("error", job, member, text)

In a step the members step in their order at (t, h), each reading its inputs from the
master's sample at release, those fed by an earlier member from that member's new outputs.
The child ignores SIGINT and SIGHUP: the master notes the signals and ends the run, then
stops its workers.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import time


class WorkerDied(RuntimeError):
    """The worker's process ended (the message says how)."""


def _serve(conn, members: list, links: list) -> None:
    """The child's loop: build and initialize the members, then one job per message."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    comps = []
    try:
        for name, build in members:
            comps.append((name, build()))
        for _, c in comps:
            c.initialize()
    except Exception as exc:  # noqa: BLE001 - every failure goes back to the master
        conn.send(("error", -1, comps[-1][0] if comps else members[0][0],
                   f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ready",))
    while True:
        try:
            msg = conn.recv()
        except EOFError:  # the master went away
            break
        if msg[0] == "stop":
            break
        try:
            conn.send(_job(comps, links, *msg[1:]))
        except (BrokenPipeError, ConnectionResetError, OSError):  # the master went away
            break
    for _, c in comps:
        c.terminate()
    conn.close()


def _job(comps: list, links: list, job: int, t: float, h: float, inputs: dict) -> tuple:
    """One job: the members step in order, an earlier member's outputs fed to the later."""
    start = time.perf_counter()
    fresh: dict = {}
    name = comps[0][0]
    try:
        for name, comp in comps:
            u = dict(inputs[name])
            for src, out, target, inp in links:
                if target == name and src in fresh:
                    u[inp] = fresh[src][out]
            comp.take_inputs(u)
            comp.do_step(t, h)
            fresh[name] = comp.get_outputs()
    except Exception as exc:  # noqa: BLE001 - every failure goes back to the master
        return ("error", job, name, f"{type(exc).__name__}: {exc}")
    return ("done", job, fresh, start, time.perf_counter())


class Worker:
    """The master's end of one worker: ``members`` (name, build) in stepping order, ``links``
    the connections between them (source, output, target, input)."""

    def __init__(self, name: str, members: list, links: list):
        self.name, self.members, self.links = name, list(members), list(links)
        self.names = [n for n, _ in self.members]
        self._proc = self._conn = None

    def start(self) -> None:
        """Spawn the child and wait until its components are initialized."""
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, name=f"duet-worker-{self.name}", daemon=True,
                                 args=(child, self.members, self.links))
        self._proc.start()
        child.close()
        reply = self._receive()
        if reply[0] == "error":
            raise WorkerDied(f"{reply[2]}: {reply[3]}")

    def send(self, job: int, t: float, h: float, inputs: dict) -> None:
        """Release job ``job`` at (t, h) with the members' inputs; does not wait."""
        try:
            self._conn.send(("step", job, t, h, inputs))
        except (BrokenPipeError, ConnectionResetError, OSError):
            raise WorkerDied(self._how()) from None

    def poll(self):
        """The reply that has arrived, else None (never waits)."""
        if self._conn is None or not self._conn.poll():
            return None
        return self._receive()

    def _receive(self):
        """The next reply; a :class:`WorkerDied` when the child has gone."""
        try:
            return self._conn.recv()
        except (EOFError, ConnectionResetError, OSError):
            raise WorkerDied(self._how()) from None

    def _how(self) -> str:
        """How the child ended."""
        self._proc.join(5)
        code = self._proc.exitcode
        how = (f"was killed by {signal.Signals(-code).name}" if code is not None and code < 0
               else f"ended with exit code {code}")
        return f"its worker process ({self.name}) {how}"

    def stop(self) -> None:
        """Ask the child to end (jobs still running are given up), then make sure it has."""
        if self._conn is not None:
            try:
                self._conn.send(("stop",))
            except (BrokenPipeError, ConnectionResetError, OSError):
                pass
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            _end(self._proc)
            self._proc = None


def _end(proc) -> None:
    """Wait for the child to end: 10 s (a job finishing), then SIGTERM, then SIGKILL."""
    for wait, hurry in ((10.0, proc.terminate), (5.0, proc.kill)):
        proc.join(wait)
        if proc.exitcode is not None:
            return
        hurry()
    proc.join()
