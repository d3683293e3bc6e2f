"""Eclipse SUMO from its PyPI packages: binaries, tools, and a libsumo session.

``eclipse-sumo`` ships the binaries (``sumo``, ``netgenerate``, ...) and the Python tools
(``randomTrips.py``) under ``sumo.SUMO_HOME``; ``libsumo`` is the simulator as a Python
extension (same API as TraCI, no socket). Everything here raises `SumoError` subclasses with
a one-line message (what failed and SUMO's own first error line), keeping the cause.

libsumo holds one simulation per process: `Session` starts it and always closes it.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "SumoError",
    "SumoNotFound",
    "SumoStartError",
    "StepResult",
    "Session",
    "sumo_home",
    "binary",
    "tool",
    "run_tool",
    "sumo_version",
]

INSTALL_HINT = "install the sim extra: pip install -e '.[sim]'"


class SumoError(RuntimeError):
    """SUMO could not do what was asked; the message is one line, the cause is kept."""


class SumoNotFound(SumoError):
    """The SUMO packages (``eclipse-sumo``, ``libsumo``) are not installed."""


class SumoStartError(SumoError):
    """SUMO (binary, tool or libsumo) failed to start or stopped with an error."""


def sumo_home() -> Path:
    """``SUMO_HOME`` of the ``eclipse-sumo`` package (its ``bin/``, ``tools/``, ``data/``)."""
    try:
        import sumo
    except ImportError as exc:
        raise SumoNotFound(f"SUMO is not installed ({exc}); {INSTALL_HINT}") from exc
    home = getattr(sumo, "SUMO_HOME", None)
    if not home or not Path(home, "bin").is_dir():
        raise SumoNotFound(f"the 'sumo' module found has no SUMO_HOME with bin/; {INSTALL_HINT}")
    return Path(home)


def binary(name: str) -> Path:
    """Path of a SUMO binary (``sumo``, ``netgenerate``, ``duarouter``, ...)."""
    path = sumo_home() / "bin" / name
    if not path.exists():
        raise SumoNotFound(f"SUMO binary {name!r} not found in {path.parent}; {INSTALL_HINT}")
    return path


def tool(name: str) -> Path:
    """Path of a SUMO Python tool under ``tools/`` (e.g. ``randomTrips.py``)."""
    path = sumo_home() / "tools" / name
    if not path.exists():
        raise SumoNotFound(f"SUMO tool {name!r} not found in {path.parent}; {INSTALL_HINT}")
    return path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["SUMO_HOME"] = str(sumo_home())  # the tools find duarouter and the XML schemas here
    return env


def _first_error(text: str) -> str:
    """SUMO's first ``Error:`` line (else the last non-empty line) of some output."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        if ln.startswith("Error:") or "Error" in ln.split(":")[0]:
            return ln
    return lines[-1] if lines else "no output"


def run_tool(cmd: list[str], what: str, timeout_s: float = 600.0) -> None:
    """Run a SUMO binary or tool; raise SumoStartError with its first error line on failure.

    ``cmd[0]`` may be a ``.py`` tool path, run with this interpreter.
    """
    if cmd and str(cmd[0]).endswith(".py"):
        cmd = [sys.executable, *cmd]
    try:
        res = subprocess.run([str(c) for c in cmd], capture_output=True, text=True,
                             env=_env(), timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise SumoStartError(f"{what} failed to run: {exc}") from exc
    if res.returncode != 0:
        raise SumoStartError(f"{what} failed (exit {res.returncode}): "
                             f"{_first_error(res.stderr + res.stdout)}")


def _libsumo():
    try:
        import libsumo
    except ImportError as exc:
        raise SumoNotFound(f"libsumo is not installed ({exc}); {INSTALL_HINT}") from exc
    return libsumo


def sumo_version() -> str:
    """The SUMO release of the installed libsumo, e.g. ``"1.28.0"``."""
    return _libsumo().getVersion()[1].removeprefix("SUMO ").strip()


@contextlib.contextmanager
def _stderr_to(path: Path):
    """Point file descriptor 2 at ``path`` (SUMO's C++ core writes its errors there)."""
    sys.stderr.flush()
    saved = os.dup(2)
    with open(path, "wb") as fh:
        os.dup2(fh.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)


@dataclass(frozen=True)
class StepResult:
    """What one step produced: the step's simulation time (s, as SUMO's outputs label it), vehicles that departed, arrived (left the
    network at their destination) or started teleporting in this step, and the watched
    vehicles' states: id -> (speed m/s, longitudinal acceleration m/s^2, x m, y m, heading
    degrees clockwise from north). The acceleration is SUMO's own (the speed change of the
    last step over the step length); x, y are network coordinates."""

    t_s: float
    departed: tuple[str, ...]
    arrived: tuple[str, ...]
    teleporting: tuple[str, ...]
    states: dict[str, tuple[float, float, float, float, float]]


class Session:
    """A libsumo simulation of a ``.sumocfg``, stepped by `step`.

    Parameters
    ----------
    config : the scenario's ``.sumocfg`` (network, routes, step length, seed, end time).
    watch : vehicle ids whose state is read each step; None = every vehicle.
    extra_args : further ``sumo`` options.

    Use as a context manager (or call `close`): libsumo allows one simulation per process.
    """

    def __init__(self, config: str | Path, watch=None, extra_args: tuple[str, ...] = ()):
        self._ls = _libsumo()
        from libsumo import constants as tc

        self._vars = (tc.VAR_SPEED, tc.VAR_ACCELERATION, tc.VAR_POSITION, tc.VAR_ANGLE)
        self._watch = None if watch is None else set(watch)
        config = Path(config)
        if not config.is_file():
            raise SumoStartError(f"SUMO failed to start: config {config} does not exist")
        args = ["sumo", "-c", str(config), "--no-step-log", "true", "--no-warnings", "true",
                *extra_args]
        with tempfile.TemporaryDirectory() as tmp:
            err = Path(tmp) / "stderr.txt"
            try:
                with _stderr_to(err):
                    self._ls.start(args)
            except Exception as exc:  # noqa: BLE001 - libsumo raises TraCIException/FatalTraCIError
                text = err.read_text(errors="replace") if err.exists() else ""
                raise SumoStartError(f"SUMO failed to start on {config}: "
                                     f"{_first_error(text) if text else exc}") from exc
        self.closed = False
        self.version = sumo_version()
        self.step_s = float(self._ls.simulation.getDeltaT())

    @property
    def t_s(self) -> float:
        """Current simulation time, s."""
        return float(self._ls.simulation.getTime())

    def pending(self) -> int:
        """Vehicles on the network or still to be inserted (0: the simulation is done)."""
        return int(self._ls.simulation.getMinExpectedNumber())

    def vehicle_type(self, vid: str) -> tuple[str, str]:
        """(vehicle type id, vehicle class) of a vehicle on the network."""
        v = self._ls.vehicle
        return str(v.getTypeID(vid)), str(v.getVehicleClass(vid))

    def step(self) -> StepResult:
        """Advance one step; subscribe departed watched vehicles; return the step's result."""
        ls = self._ls
        try:
            ls.simulationStep()
        except Exception as exc:  # noqa: BLE001 - a SUMO error during the run
            raise SumoStartError(f"SUMO stopped with an error at t={self.t_s:g} s: {exc}") from exc
        sim = ls.simulation
        departed = tuple(sim.getDepartedIDList())
        for vid in departed:
            if self._watch is None or vid in self._watch:
                ls.vehicle.subscribe(vid, self._vars)
        teleporting = tuple(sim.getStartingTeleportIDList())
        sp, ac, pos, ang = self._vars
        states = {vid: (r[sp], r[ac], r[pos][0], r[pos][1], r[ang])
                  for vid, r in ls.vehicle.getAllSubscriptionResults().items() if r}
        # SUMO labels the state computed by a step with the step's own time (its FCD output
        # and all other outputs do); getTime() already reads the next step's time
        t = round(float(sim.getTime()) - self.step_s, 9)
        return StepResult(t, departed, tuple(sim.getArrivedIDList()), teleporting, states)

    def close(self) -> None:
        """End the simulation (idempotent)."""
        if not self.closed:
            self.closed = True
            with contextlib.suppress(Exception):
                self._ls.close()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
