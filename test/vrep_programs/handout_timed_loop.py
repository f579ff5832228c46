"""The handout's timed control loop (section 1.3 / 3) on rob1a_v02: move to a wall, turn."""

import time

import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
loopIterationTime = 0.1
setPoint = 0.6
t_start = time.time()
while time.time() - t_start < 30.0:
    t0 = time.time()
    distFront, distLeft = rb.get_multiple_sonars(["front", "left"])
    if distFront != 0 and distFront < setPoint:
        rb.set_speed(40, -40)  # in-place turn to the right
    else:
        rb.set_speed(60, 60)
    execTime = time.time() - t0
    deltaTime = loopIterationTime - execTime
    if deltaTime > 0:
        time.sleep(deltaTime)
rb.stop()
odoLeft, odoRight = rb.get_odometers()
print("odometers", odoLeft, odoRight, "heading", round(rb.get_heading(), 1), "elapsed", round(time.time() - t_start, 3))
