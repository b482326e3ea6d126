"""The live terminal view of ``icarus run --watch``: the three lanes around the agent, and its stack.

Returns rich renderables; the CLI owns the console and the refresh loop.
"""

from __future__ import annotations

from rich.console import Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from .. import display
from .params import MPH
from .world import LANE_NAMES, FreewayWorld

BEHIND, AHEAD = 250.0, 750.0  # feet of road shown behind and ahead of the agent
# A traffic car's colour by its speed: below each bound (mph) the colour beside it.
SPEED_COLOURS = ((50.0, "red"), (58.0, "yellow"), (66.0, "cyan"), (float("inf"), "magenta"))


def speed_colour(mph: float) -> str:
    return next(colour for bound, colour in SPEED_COLOURS if mph < bound)


def road(world: FreewayWorld, width: int = 80) -> Text:
    """Lanes as rows of characters; each column covers (BEHIND + AHEAD) / width feet."""
    s, traffic = world.settings, world.road
    L, scale = s.road_length, (BEHIND + AHEAD) / width
    rows = [[(" ", "")] * width for _ in range(s.lanes)]
    for car in range(world.n):
        rel = (float(traffic.x[car]) - world.ax + L / 2) % L - L / 2
        column = int((rel + BEHIND) / scale)
        if 0 <= column < width:
            rows[int(traffic.lane[car])][column] = ("█", speed_colour(float(traffic.v[car]) / MPH))
    agent = int(BEHIND / scale)
    mark = "▶" if world.agent_from is None else ("◥" if world.agent_lane < world.agent_from else "◢")
    rows[world.agent_lane][agent] = (mark, "bold green")
    if world.agent_from is not None:
        rows[world.agent_from][agent] = ("▷", "green")
    text = Text()
    edge = "═" * width
    text.append(edge + "\n", style="dim")
    for lane, row in enumerate(rows):
        for char, style in row:
            text.append(char, style=style)
        text.append(f"  {LANE_NAMES[lane]}\n")
        text.append(("═" if lane == s.lanes - 1 else "┄") * width + "\n", style="dim")
    return text


def dashboard(world: FreewayWorld, step, metrics, width: int = 80, values: dict | None = None) -> Group:
    """The road, the agent's state, the calling stack (with option values) and the metrics so far."""
    state = Table.grid(padding=(0, 2))
    tti = world.sense_time_to_impact()
    gap = world.sense_distance_ahead()
    state.add_row("cycle", f"{step.cycle}", "time", f"{world.time:.1f} s")
    state.add_row("speed", f"{world.av / MPH:.1f} mph", "target", f"{world.settings.agent.target_speed:g} mph")
    state.add_row("gap ahead", "-" if gap is None else f"{gap:.0f} ft", "impact in", "-" if tti is None else f"{tti:.1f} s")
    state.add_row("lane", LANE_NAMES[world.agent_lane], "nearby cars", f"{world.sense_nearby_cars()}")
    summary = metrics.summary()
    totals = Table.grid(padding=(0, 2))
    totals.add_row("lane changes", str(summary["lane_changes"]), "cutoffs", str(summary["cutoffs"]),
                   "collisions", str(summary["collisions"]), "passed", str(summary["passed"]))
    return Group(
        Panel(road(world, width), title="freeway", subtitle="█ slow→fast: red yellow cyan magenta  ▶ agent"),
        state,
        Panel(display.stack_tree(step.decision, values), title="calling stack"),
        totals,
    )
