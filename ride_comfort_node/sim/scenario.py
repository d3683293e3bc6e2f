"""The built-in SUMO scenario: a generated grid city with random trips, fixed seed.

`build` writes into a folder: the network (``netgenerate --grid``: N x N junctions, all with
traffic lights, ``spacing_m`` long streets, 50 km/h), random passenger-car trips routed by
``randomTrips.py`` (which calls ``duarouter``; each car departs from rest), and a ``scenario.sumocfg`` holding the step
length, seed, end time and teleport setting. libsumo (`sumo.Session`) and the ``sumo`` binary
run the same ``.sumocfg`` to the same trajectories, which is how the tests check the logs.

Given a network of one's own (``net=...``), only the trips are generated on it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from .sumo import SumoStartError, binary, run_tool, tool

__all__ = ["ScenarioSettings", "Scenario", "build", "FIRST_DEPART_S"]

#: the first trip departs at this simulation time, s
FIRST_DEPART_S = 1.0


@dataclass(frozen=True)
class ScenarioSettings:
    """What the built-in scenario is made of.

    Attributes
    ----------
    grid_n : junctions per side of the grid (>= 2).
    spacing_m : street length between junctions, m.
    speed_mps : speed limit of every street, m/s (13.89 = 50 km/h).
    vehicles : number of random trips (one vehicle each).
    duration_s : simulated time, s (the ``.sumocfg`` end time).
    depart_window_s : trips depart evenly over ``FIRST_DEPART_S`` + [0, depart_window_s);
        None = the first half of ``duration_s`` (so most trips finish inside the run).
    step_s : simulation step, s.
    seed : random seed of the trips and of SUMO's driver imperfection.
    min_trip_m : shortest straight-line trip length, m (no trivially short drives).
    time_to_teleport_s : SUMO's jam resolution (a vehicle stuck this long is teleported);
        -1 = never.
    """

    grid_n: int = 6
    spacing_m: float = 200.0
    speed_mps: float = 13.89
    vehicles: int = 300
    duration_s: float = 900.0
    depart_window_s: float | None = None
    step_s: float = 0.1
    seed: int = 1
    min_trip_m: float = 600.0
    time_to_teleport_s: float = 300.0

    def validate(self) -> ScenarioSettings:
        """Return self, or raise ValueError naming the first bad setting."""
        checks = (
            ("grid_n", self.grid_n >= 2, ">= 2"),
            ("spacing_m", self.spacing_m > 0 and math.isfinite(self.spacing_m), "> 0 m"),
            ("speed_mps", self.speed_mps > 0 and math.isfinite(self.speed_mps), "> 0 m/s"),
            ("vehicles", self.vehicles >= 1, ">= 1"),
            ("duration_s", self.duration_s > 0 and math.isfinite(self.duration_s), "> 0 s"),
            ("step_s", 0 < self.step_s <= 1.0, "in (0, 1] s"),
            ("depart_window_s", self.depart_window_s is None
             or 0 < self.depart_window_s <= self.duration_s, f"in (0, duration {self.duration_s:g}] s"),
            ("min_trip_m", self.min_trip_m >= 0, ">= 0 m"),
        )
        for name, ok, need in checks:
            if not ok:
                raise ValueError(f"{name}={getattr(self, name)!r}: must be {need}")
        return self

    @property
    def window_s(self) -> float:
        """The departure window, s."""
        return self.depart_window_s if self.depart_window_s is not None else self.duration_s / 2

    def label(self, net: Path | None = None) -> str:
        """A short scenario name for log metadata, e.g. ``grid6x6-200m-300veh``."""
        where = net.name if net is not None else (
            f"grid{self.grid_n}x{self.grid_n}-{self.spacing_m:g}m")
        return f"{where}-{self.vehicles}veh-{self.duration_s:g}s"


@dataclass(frozen=True)
class Scenario:
    """A scenario on disk: ``.sumocfg`` plus the network and route files it names."""

    config: Path
    net: Path
    routes: Path
    settings: ScenarioSettings
    label: str

    def description(self) -> dict:
        """Settings and file names, for metadata."""
        return {"label": self.label, "net": self.net.name, **asdict(self.settings)}


def _grid_network(s: ScenarioSettings, path: Path) -> None:
    run_tool([binary("netgenerate"), "--grid", "--grid.number", s.grid_n,
              "--grid.length", repr(float(s.spacing_m)), "--default.speed", repr(float(s.speed_mps)),
              "--default.junctions.type", "traffic_light", "--seed", s.seed,
              "--no-warnings", "true", "-o", path], "netgenerate")


def _random_trips(s: ScenarioSettings, net: Path, routes: Path, trips: Path) -> None:
    period = s.window_s / s.vehicles
    # departures at b, b + p, ..., b + (N-1) p: the end lies half a period after the last one,
    # so rounding cannot add an (N+1)-th trip; b = FIRST_DEPART_S keeps every stamp > 0
    # (a zero header stamp means "unset" in ROS)
    b = FIRST_DEPART_S
    run_tool([tool("randomTrips.py"), "-n", net, "-r", routes, "-o", trips,
              "-b", repr(b), "-e", repr(b + period * (s.vehicles - 0.5)), "-p", repr(period),
              "--seed", s.seed, "--min-distance", repr(float(s.min_trip_m)),
              "--vehicle-class", "passenger", "--validate",
              # a drive starts from rest (SUMO would insert the car at the speed limit)
              "--trip-attributes", 'departSpeed="0"'], f"randomTrips.py on {net.name}")


def _config_xml(net: Path, routes: Path, s: ScenarioSettings) -> str:
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<configuration>\n'
        f'    <input>\n        <net-file value="{net}"/>\n'
        f'        <route-files value="{routes.name}"/>\n    </input>\n'
        f'    <time>\n        <begin value="0"/>\n        <end value="{s.duration_s!r}"/>\n'
        f'        <step-length value="{s.step_s!r}"/>\n    </time>\n'
        f'    <processing>\n        <time-to-teleport value="{s.time_to_teleport_s!r}"/>\n'
        '    </processing>\n'
        f'    <random_number>\n        <seed value="{int(s.seed)}"/>\n    </random_number>\n'
        '</configuration>\n'
    )


def build(settings: ScenarioSettings, directory: str | Path, net: str | Path | None = None) -> Scenario:
    """Write the scenario into ``directory`` (created); return it.

    Parameters
    ----------
    settings : validated here.
    directory : output folder for ``grid.net.xml`` (unless ``net`` is given),
        ``trips.rou.xml`` and ``scenario.sumocfg``.
    net : an existing SUMO network (``.net.xml``) to use instead of the generated grid.

    Raises ValueError for bad settings, SumoError when SUMO is missing or a tool fails.
    """
    s = settings.validate()
    d = Path(directory).resolve()  # SUMO resolves the .sumocfg's file names from its folder
    d.mkdir(parents=True, exist_ok=True)
    if net is None:
        net_path = d / "grid.net.xml"
        _grid_network(s, net_path)
    else:
        net_path = Path(net).resolve()
        if not net_path.is_file():
            raise FileNotFoundError(f"--net {net}: no such file")
    routes = d / "trips.rou.xml"
    _random_trips(s, net_path, routes, d / "trips.trips.xml")
    if not routes.is_file():
        raise SumoStartError(f"randomTrips.py wrote no routes for {net_path.name}")
    config = d / "scenario.sumocfg"
    # absolute net path when it lies elsewhere; SUMO resolves relative names from the .sumocfg
    net_ref = net_path if net_path.parent != d else Path(net_path.name)
    config.write_text(_config_xml(net_ref, routes, s))
    return Scenario(config, net_path, routes, s, s.label(None if net is None else net_path))
