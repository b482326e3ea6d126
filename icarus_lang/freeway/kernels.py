"""The traffic model's per-cycle loops, compiled with numba.

At 77 vehicles a numpy call costs about half a microsecond whatever its
size; a cycle of IDM made some twenty of them and a MOBIL decision some
fifty, so the world spent more time dispatching than computing. These
loops do the arithmetic of the numpy reference in ``traffic.py``
operation for operation, in the same order, so the two agree to the last
bit (tests/test_freeway.py checks it on every run) at the default IDM
exponent of 4; another exponent goes through libm's pow here and numpy's
vector code there, which may differ in the last bit. Division follows
numpy's rules (a zero divisor gives inf or NaN, not an exception).

Numba compiles the loops on first use (about a second) and caches the
result beside this file, or where NUMBA_CACHE_DIR says, or under the
user's home; with none of them writable it compiles them in every process.
"""

from __future__ import annotations

import math

from numba import njit

from .params import IDM


def _compiled(**options):
    def compile_(function):
        try:
            return njit(cache=True, error_model="numpy", **options)(function)
        except RuntimeError:  # nowhere to cache (a read-only install, no writable home)
            return njit(error_model="numpy", **options)(function)
    return compile_


def idm_constants(p: IDM) -> tuple[float, float, float, float, float, float]:
    """The IDM parameters as the kernels take them: a, 1/(2 sqrt(ab)) as traffic.idm_accel has it, T, s0, b_max, delta."""
    return p.accel, 0.5 / math.sqrt(p.accel * p.comfortable_decel), p.time_headway, p.min_gap, p.max_decel, p.exponent


@_compiled(inline="always")
def _idm(v, v0, gap, v_lead, a, k, headway, min_gap, max_decel, exponent):
    # traffic.idm_accel's operations in its order, so that the rounding agrees
    s = (v - v_lead) * k
    s += headway
    s *= v
    if s < 0.0:
        s = 0.0
    s += min_gap
    s /= gap if gap > 0.1 else 0.1
    s *= s
    r = v / v0
    if exponent == 4.0:
        r *= r
        r *= r
    else:
        r = r**exponent
    r += s
    accel = a - a * r
    return accel if accel > -max_decel else -max_decel


@_compiled()
def follow(x, v, v0, leader, alone, length, car, a, k, headway, min_gap, max_decel, exponent, ahead, gap, accel):
    """Gaps to each entry's leader (``ahead``: leader minus own position on the ring; ``gap``: bumper
    to bumper) and each entry's IDM acceleration; entries in ``alone`` have the ring to themselves."""
    m = x.shape[0]
    for i in range(m):
        ahead[i] = (x[leader[i]] - x[i]) % length
    for j in alone:
        ahead[j] = length
    for i in range(m):
        g = ahead[i] - car
        gap[i] = g
        accel[i] = _idm(v[i], v0[i], g, v[leader[i]], a, k, headway, min_gap, max_decel, exponent)


@_compiled()
def integrate(x, v, accel, dt, length, dx):
    """One time step for the traffic cars: speed by ``accel`` (never below 0), position by the mean speed."""
    half = 0.5 * dt
    for i in range(x.shape[0]):
        vn = v[i] + accel[i] * dt
        if vn < 0.0:
            vn = 0.0
        d = (v[i] + vn) * half
        dx[i] = d
        v[i] = vn
        x[i] = (x[i] + d) % length


@_compiled()
def mobil(x, v, v0, accel, key, order, starts, counts, leader, follower, car, lane, bias, length, car_len,
          a, k, headway, min_gap, max_decel, exponent, politeness, threshold, safe_decel, out_gain, out_car, out_lane):
    """MOBIL's incentive and safety for each candidate move (``car`` to ``lane``, with its ``bias``),
    as traffic.mobil_candidates computes them. Writes the moves allowed to the ``out_`` arrays, in
    the order of the candidates, and returns how many there are."""
    m, found = x.shape[0], 0
    for j in range(car.shape[0]):
        c, target = car[j], lane[j]
        xc = x[c]
        start, count = starts[target], counts[target]
        end = start + count
        if count > 0:
            probe = target * length + xc
            lo, hi = 0, key.shape[0]  # the first key above probe (searchsorted, side right)
            while lo < hi:
                mid = (lo + hi) // 2
                if key[mid] <= probe:
                    lo = mid + 1
                else:
                    hi = mid
            new_lead = order[(start if lo >= end else lo) % m]
            new_follow = order[(end - 1 if lo - 1 < start else lo - 1) % m]
            gap_ahead = (x[new_lead] - xc) % length - car_len
            gap_behind = (xc - x[new_follow]) % length - car_len
            a_self = _idm(v[c], v0[c], gap_ahead, v[new_lead], a, k, headway, min_gap, max_decel, exponent)
            a_new_follower = _idm(v[new_follow], v0[new_follow], gap_behind, v[c], a, k, headway, min_gap,
                                  max_decel, exponent)
            new_follower_gain = a_new_follower - accel[new_follow]
        else:  # an empty lane: nobody ahead or behind, as if led by a car as fast as itself
            gap_ahead = gap_behind = length
            a_self = _idm(v[c], v0[c], length, v[c], a, k, headway, min_gap, max_decel, exponent)
            a_new_follower = 0.0
            new_follower_gain = 0.0
        old_follow, old_lead = follower[c], leader[c]
        if old_follow == c:
            old_follower_gain = 0.0
        else:
            gap_old = length if old_lead == old_follow else (x[old_lead] - x[old_follow]) % length - car_len
            old_follower_gain = _idm(v[old_follow], v0[old_follow], gap_old, v[old_lead], a, k, headway, min_gap,
                                     max_decel, exponent) - accel[old_follow]
        incentive = a_self - accel[c] + politeness * (new_follower_gain + old_follower_gain) + bias[j]
        if (incentive > threshold and gap_ahead > 0 and gap_behind > 0
                and (count == 0 or a_new_follower > -safe_decel)):
            out_gain[found], out_car[found], out_lane[found] = incentive, c, target
            found += 1
    return found
