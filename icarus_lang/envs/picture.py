"""The freeway around the agent as an RGB image, drawn with numpy: ``render_mode="rgb_array"``.

The same stretch of road as ``icarus run --watch`` (``freeway/view.py``):
250 ft behind the agent to 750 ft ahead, left lane at the top, traffic
coloured by speed as there, the agent green (light green in the lane it
is leaving during a lane change).
"""

from __future__ import annotations

import numpy as np

from ..freeway.params import MPH
from ..freeway.view import AHEAD, BEHIND, speed_colour
from ..freeway.world import FreewayWorld

FEET_PER_PIXEL = 2.0
LANE_PIXELS = 24  # each lane's height
CAR_PIXELS = 14  # a car's height within its lane
MARGIN = 6  # the verge above and below the road (pixels)
RGB = {"red": (220, 50, 47), "yellow": (230, 190, 40), "cyan": (42, 161, 200), "magenta": (200, 60, 180),
       "agent": (40, 200, 60), "leaving": (150, 230, 160), "road": (70, 70, 70), "verge": (30, 110, 40),
       "line": (235, 235, 235)}


def size(lanes: int) -> tuple[int, int]:
    """(height, width) of the image, in pixels."""
    return 2 * MARGIN + lanes * LANE_PIXELS, int((BEHIND + AHEAD) / FEET_PER_PIXEL)


def draw(world: FreewayWorld) -> np.ndarray:
    """An image of shape (height, width, 3), uint8."""
    s, traffic = world.settings, world.road
    height, width = size(s.lanes)
    image = np.empty((height, width, 3), dtype=np.uint8)
    image[:] = RGB["verge"]
    image[MARGIN:height - MARGIN] = RGB["road"]
    for lane in range(1, s.lanes):  # dashed lines between lanes, solid edges
        row = MARGIN + lane * LANE_PIXELS
        image[row, (np.arange(width) // 10) % 2 == 0] = RGB["line"]
    image[MARGIN - 1] = image[height - MARGIN] = RGB["line"]
    L = s.road_length
    for car in range(world.n):
        rel = (float(traffic.x[car]) - world.ax + L / 2) % L - L / 2
        _car(image, int(traffic.lane[car]), rel, s.car_length, RGB[speed_colour(float(traffic.v[car]) / MPH)])
    if world.agent_from is not None:
        _car(image, world.agent_from, 0.0, s.car_length, RGB["leaving"])
    _car(image, world.agent_lane, 0.0, s.car_length, RGB["agent"])
    return image


def _car(image: np.ndarray, lane: int, rel: float, length: float, colour) -> None:
    """A car whose front is ``rel`` feet ahead of the agent's front, clipped to the image."""
    front = int((rel + BEHIND) / FEET_PER_PIXEL)
    back = int((rel - length + BEHIND) / FEET_PER_PIXEL)
    left, right = max(back, 0), min(front + 1, image.shape[1])
    if left >= right:
        return
    top = MARGIN + lane * LANE_PIXELS + (LANE_PIXELS - CAR_PIXELS) // 2
    image[top:top + CAR_PIXELS, left:right] = colour
