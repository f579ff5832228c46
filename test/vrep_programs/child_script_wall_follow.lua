-- A P3-DX child script in the style of lab report 001: 16 sonars read in sensing,
-- a small state machine (avoid / follow / wander) in actuation, sonar hits drawn as points.
function sysCall_init()
    sonars = {}
    ranges = {}
    for i = 1, 16 do
        sonars[i] = sim.getObjectHandle("Pioneer_p3dx_ultrasonicSensor" .. i)
        ranges[i] = 0
    end
    leftMotor = sim.getObjectHandle("Pioneer_p3dx_leftMotor")
    rightMotor = sim.getObjectHandle("Pioneer_p3dx_rightMotor")
    robot = sim.getObjectHandle("Pioneer_p3dx")
    angles = {}
    for i = 1, 8 do angles[i] = 90 - (i - 1) * 180 / 7 end
    hits = sim.addDrawingObject(sim.drawing_points, 2, 0.0, -1, 100000)
    state = "wander"
    print("child script started")
end

function sysCall_sensing()
    local pos = sim.getObjectPosition(robot, -1)
    local gamma = sim.getObjectOrientation(robot, -1)[3]
    for i = 1, 16 do
        local res, dist = sim.readProximitySensor(sonars[i])
        if res > 0 then
            ranges[i] = dist
            if i <= 8 then
                local a = math.rad(angles[i]) + gamma
                sim.addDrawingObjectItem(hits, {pos[1] + (dist + 0.15) * math.cos(a), pos[2] + (dist + 0.15) * math.sin(a), pos[3]})
            end
        else
            ranges[i] = 0
        end
    end
end

local function near(i, limit)
    return ranges[i] > 0 and ranges[i] < limit
end

function sysCall_actuation()
    local v, w
    local previous = state
    if near(3, 0.6) or near(4, 0.5) or near(5, 0.5) or near(6, 0.6) then
        state = "avoid"
        v, w = 0.05, 0.9
    elseif near(8, 0.9) or near(7, 0.9) then
        state = "follow"
        local side = ranges[8]
        if not near(8, 0.9) then side = ranges[7] * 0.8 end
        local e = side - 0.4
        v, w = 0.3, math.max(-0.9, math.min(0.9, -2.5 * e))
    else
        state = "wander"
        v, w = 0.3, 0
    end
    if state ~= previous then print("state", state) end
    sim.setJointTargetVelocity(leftMotor, (v - 0.1655 * w) / 0.0975)
    sim.setJointTargetVelocity(rightMotor, (v + 0.1655 * w) / 0.0975)
end

function sysCall_cleanup()
    print("child script done at", sim.getSimulationTime())
end
