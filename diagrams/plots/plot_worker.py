"""A second process that draws ``overview.png`` while the first one simulates.

Importing matplotlib takes about 0.6 s here, as long as the whole simulation of
Fig. 4, and a thread cannot overlap it (the GIL).  ``redundant-arm simulate``
therefore starts this worker (``python -m diagrams.plots.plot_worker``) at
its very start, before it imports pydrake.  The worker imports matplotlib
(Agg) and :mod:`diagrams.plots.figures` (no pydrake) on the second core,
then reads one job from its stdin: the arrays and numbers that
:func:`~diagrams.plots.figures.plot_overview` reads (:func:`overview_data`),
a title and the file to write.  It writes the figure with
:func:`~diagrams.plots.figures.save_overview`, the same function the process
would call itself, and prints ``ok``.

:class:`OverviewWorker` is the caller's side: :meth:`~OverviewWorker.submit`
hands the job over as soon as the result exists, :meth:`~OverviewWorker.wait`
collects the file.  Nothing is lost if the worker fails: ``wait`` then says
why, and the caller draws the figure in its own process (``diagrams.cli``).
The job is a pickle on a pipe between a process and the child it started.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import types
from pathlib import Path

#: Attributes of a result that plot_overview and its helpers read; absent ones are left out.
OVERVIEW_FIELDS = ("t", "tip", "tip_desired", "tau", "q", "gain_update_times", "peak_torque_Nm", "boundary_times_s", "extra_summary")

#: Longest wait (s) for the worker to finish a job before the caller draws the figure itself.
TIMEOUT_S = 60.0


def overview_data(result) -> dict:
    """The part of ``result`` that :func:`~diagrams.plots.figures.plot_overview` reads, as plain values.

    Parameters
    ----------
    result : SimulationResult
        A run; of :data:`OVERVIEW_FIELDS`, the attributes it has (not None)
        are taken, and its ``stats.max_tip_error_m`` (m) if it has stats.

    Returns
    -------
    dict
        Picklable: ``{field: value}``, and ``max_tip_error_m``.
    """
    data = {name: getattr(result, name) for name in OVERVIEW_FIELDS if getattr(result, name, None) is not None}
    stats = getattr(result, "stats", None)
    if stats is not None:
        data["max_tip_error_m"] = float(stats.max_tip_error_m)
    return data


def result_view(data: dict):
    """An object with the attributes of :func:`overview_data`'s dict, for the plot functions.

    Parameters
    ----------
    data : dict
        As :func:`overview_data` returns it.

    Returns
    -------
    types.SimpleNamespace
        One attribute per field, and ``stats.max_tip_error_m`` when ``data``
        has it.
    """
    view = types.SimpleNamespace(**{k: v for k, v in data.items() if k != "max_tip_error_m"})
    if "max_tip_error_m" in data:
        view.stats = types.SimpleNamespace(max_tip_error_m=data["max_tip_error_m"])
    return view


class OverviewWorker:
    """Start the worker now; later hand it a result (:meth:`submit`) and collect the file (:meth:`wait`).

    Parameters
    ----------
    command : list of str, optional
        The worker's command line; default this module run by the same Python.
    """

    def __init__(self, command=None):
        self.command = list(command) if command is not None else [sys.executable, "-m", __name__]
        self._thread, self._answer, self._out_dir, self._start_error = None, {}, None, None
        try:
            self._proc = subprocess.Popen(self.command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        except OSError as exc:
            self._proc, self._start_error = None, f"{type(exc).__name__}: {exc}"

    def submit(self, result, out_dir, title: str = "") -> None:
        """Hand the worker its job and return at once: it draws while the caller goes on.

        The pipes are served by a thread (``communicate``), so neither side can
        block the other whatever the worker prints.  If the worker did not
        start, nothing is handed over and :meth:`wait` says why.

        Parameters
        ----------
        result : SimulationResult
            The run to draw (:func:`overview_data` of it is pickled).
        out_dir : str or path-like
            The folder the worker writes ``overview.png`` into.
        title : str
            The figure's title.
        """
        import threading

        self._out_dir = Path(out_dir)
        if self._proc is None:
            return
        job = pickle.dumps({"data": overview_data(result), "out_dir": str(out_dir), "title": title}, protocol=pickle.HIGHEST_PROTOCOL)
        proc, answer = self._proc, {}

        def serve():
            try:
                answer["out"], answer["err"] = proc.communicate(job)  # (a worker that died: EPIPE is ignored here)
            except Exception as exc:  # noqa: BLE001 -- reported by wait()
                answer["exc"] = exc

        self._answer = answer
        self._thread = threading.Thread(target=serve, name="overview-worker", daemon=True)
        self._thread.start()

    def wait(self):
        """Wait for the job :meth:`submit` handed over.

        Returns
        -------
        (path, None) when the worker wrote ``overview.png``, or (None, reason)
        when it did not (then nothing was written, and the caller should draw
        it itself).
        """
        if self._proc is None:
            return None, self._start_error
        proc, self._proc = self._proc, None
        path = self._out_dir / "overview.png"
        self._thread.join(TIMEOUT_S)
        if self._thread.is_alive():
            proc.kill()
            self._thread.join()
            path.unlink(missing_ok=True)
            return None, f"no answer in {TIMEOUT_S:g} s"
        if "exc" in self._answer:
            path.unlink(missing_ok=True)
            return None, f"{type(self._answer['exc']).__name__}: {self._answer['exc']}"
        out, err = self._answer["out"], self._answer["err"]
        if proc.returncode == 0 and out.decode(errors="replace").strip() == "ok" and path.is_file():
            return path, None
        path.unlink(missing_ok=True)
        lines = err.decode(errors="replace").strip().splitlines()
        return None, lines[-1] if lines else f"exit status {proc.returncode}"

    def finish(self, result, out_dir, title: str = ""):
        """:meth:`submit`, then :meth:`wait`: ``(path, None)`` or ``(None, reason)``.

        Parameters
        ----------
        result, out_dir, title
            As for :meth:`submit`.
        """
        self.submit(result, out_dir, title)
        return self.wait()

    def close(self) -> None:
        """Stop the worker if it is still running (the caller's run failed, or needs no figure)."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        self._start_error = "stopped before it finished"  # what wait() says from now on
        if proc.poll() is None:
            proc.kill()
        if self._thread is not None:
            self._thread.join()  # its communicate() returns once the worker is gone
        else:
            proc.communicate()


def main() -> int:
    """The worker: import the plotting stack, then draw the one job read from stdin."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        from diagrams.plots.figures import save_overview  # here: this process exists to import matplotlib off the main one

        job = pickle.loads(sys.stdin.buffer.read())
        save_overview(result_view(job["data"]), job["out_dir"], title=job["title"])
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group; the caller reports it
        return 130
    print("ok", flush=True)
    return 0


if __name__ == "__main__":
    status = main()
    if status == 0:  # the file is written and closed, "ok" flushed: skip the interpreter's shutdown
        sys.stderr.flush()  # (about 0.1 s with matplotlib loaded, which the caller would wait for)
        os._exit(0)
    sys.exit(status)
