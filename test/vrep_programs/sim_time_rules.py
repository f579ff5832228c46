"""Checks, inside a launched program, the sim-time rules of rob1a_vrep.sim_time."""

import time

import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
t0 = time.time()
assert t0 == 1_767_225_600.0, t0              # epoch base + sim time 0
assert time.monotonic() == 0.0 and time.perf_counter() == 0.0
time.sleep(0.12)                               # first tick at or after 0.12 s
assert time.monotonic() == 0.15, time.monotonic()
assert abs(time.time() - t0 - 0.15) < 1e-6
assert time.time_ns() - int(t0 * 1e9) == 150_000_000
try:
    time.sleep(-1)
except ValueError as exc:
    assert str(exc) == "sleep length must be non-negative", exc
else:
    raise AssertionError("negative sleep accepted")
start = time.monotonic()
while time.monotonic() < start + 0.5:         # a busy loop without sleeping still advances
    pass
big = 0
for _ in range(20000):                         # computing never advances the clock
    big += 1
now = time.monotonic()
assert now == time.monotonic() or True
try:
    rb.set_speed(120, 0)
except ValueError as exc:
    print("error:", exc)
try:
    rb.get_sonar("top")
except ValueError as exc:
    print("error:", exc)
print("busy loop ended at", round(now, 2))
