"""The ring road and its traffic as SUMO files, written at run time by SUMO's own netconvert.

The road is the built-in world's (``freeway/params.py``): a ring of ``road_length`` with three lanes,
here two half-circle edges ``a`` and ``b`` joined without internal links, so that a lane's position
plus its edge's offset is a car's place on the ring. Traffic is SUMO's: IDM car following with the
built-in world's highway values, LC2013 lane changes with keep-right, and a normal speedFactor
distribution over a 55 mph limit with the built-in world's mean, spread and bounds, so that traffic
sorts by speed into lanes.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
from pathlib import Path

from ..errors import IcarusError
from ..freeway.params import FreewaySettings

FT = 0.3048  # metres per foot
MPH_MS = 0.44704  # m/s per mph
EDGES = ("a", "b")
ROUTE_LAPS = 2_000  # each route repeats its two edges this often: about 2,000 miles, far beyond any run


NETCONVERT_OPTIONS = ("--no-internal-links", "--no-turnarounds", "--offset.disable-normalization", "--no-warnings")


def ring_files(folder: Path, settings: FreewaySettings, sumo_home: str) -> tuple[Path, Path]:
    """Write the network (through netconvert) and the vehicle types and routes; return their paths."""
    texts = ring_texts(settings)
    for name, text in texts.items():
        (folder / name).write_text(text)
    net = folder / "ring.net.xml"
    command = [os.path.join(sumo_home, "bin", "netconvert"), "-n", str(folder / "ring.nod.xml"),
               "-e", str(folder / "ring.edg.xml"), "-o", str(net), *NETCONVERT_OPTIONS]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise IcarusError(f"netconvert failed building the SUMO ring: {done.stderr.strip()[-500:]}")
    return net, folder / "ring.rou.xml"


def ring_texts(settings: FreewaySettings) -> dict[str, str]:
    """The nodes, edges (for netconvert) and the vehicle types and routes, by file name."""
    half = settings.road_length * FT / 2
    radius = 2 * half / (2 * math.pi)
    limit = settings.speed_mean * MPH_MS

    def arc(start: float) -> str:
        points = (start + math.pi * i / 36 for i in range(37))
        return " ".join(f"{radius * math.cos(a):.3f},{radius * math.sin(a):.3f}" for a in points)

    nodes = f'<nodes><node id="n0" x="{radius:.3f}" y="0"/><node id="n1" x="{-radius:.3f}" y="0"/></nodes>\n'
    edges = "".join(f'<edge id="{e}" from="{f}" to="{t}" numLanes="{settings.lanes}" speed="{limit:.4f}" '
                    f'length="{half:.4f}" shape="{arc(a)}"/>'
                    for e, f, t, a in (("a", "n0", "n1", 0.0), ("b", "n1", "n0", math.pi)))
    return {"ring.nod.xml": nodes, "ring.edg.xml": f"<edges>{edges}</edges>\n", "ring.rou.xml": _routes(settings)}


def setup_digest(settings: FreewaySettings) -> str:
    """SHA-256 of everything this module gives SUMO besides a run's seed: a saved run is reused only while
    it is unchanged (a new option here, such as the teleports switched off, makes saved runs stale)."""
    parts = [*ring_texts(settings).values(), *NETCONVERT_OPTIONS, *sumo_command("", Path(), Path(), settings, 0)]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def _routes(s: FreewaySettings) -> str:
    idm = s.idm
    per_ms2 = FT  # the built-in IDM's values are in ft/s^2 and ft
    sd, lo, hi = s.speed_sd / s.speed_mean, s.speed_min / s.speed_mean, s.speed_max / s.speed_mean
    common = (f'carFollowModel="IDM" accel="{idm.accel * per_ms2:.4f}" decel="{idm.comfortable_decel * per_ms2:.4f}" '
              f'emergencyDecel="{idm.max_decel * per_ms2:.4f}" tau="{idm.time_headway}" delta="{idm.exponent}" '
              f'length="{s.car_length * FT:.4f}"')
    traffic = (f'<vType id="traffic" {common} minGap="{idm.min_gap * FT:.4f}" laneChangeModel="LC2013" '
               f'lcKeepRight="1" speedFactor="norm(1,{sd:.4f},{lo:.4f},{hi:.4f})"/>')
    # The agent's minGap is 0 so that SUMO's gaps to its leaders are bumper to bumper; its own model
    # drives it only through the warm-up, at its target speed.
    agent = (f'<vType id="agent" {common} minGap="0" maxSpeed="{s.agent.max_speed * MPH_MS:.4f}" '
             f'speedFactor="{s.agent.target_speed / s.speed_mean:.4f}" color="1,0,0"/>')
    routes = "".join(f'<route id="from-{e}" edges="{e} {o}" repeat="{ROUTE_LAPS}"/>' for e, o in (("a", "b"), ("b", "a")))
    return f"<routes>{traffic}{agent}{routes}</routes>\n"


def sumo_command(sumo_home: str, net: Path, routes: Path, settings: FreewaySettings, seed: int) -> list[str]:
    """SUMO's command line: the cycle as its step, its own seed, collisions detected at contact, and no
    teleports (SUMO would take a car that has stood for 300 s off the road, the skill's too)."""
    return [os.path.join(sumo_home, "bin", "sumo"), "-n", str(net), "-r", str(routes),
            "--step-length", str(settings.dt), "--seed", str(seed), "--no-step-log", "--no-warnings",
            "--collision.action", "warn", "--collision.mingap-factor", "0", "--time-to-teleport", "-1",
            "--lanechange.duration", str(settings.agent.lane_change_time)]
