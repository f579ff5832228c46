-- Child script of a P3-DX in the manner of lab report 001: behaviour flags (avoid / follow /
-- wander) set from the 16 sonars, PID edge following on the right-hand side, a scatter map
-- of the sonar hits (drawing object + CSV file through Lua's io library).
function sysCall_init()
    usensors = {}
    sonarReadings = {}
    for i = 1, 16, 1 do
        usensors[i] = sim.getObjectHandle("Pioneer_p3dx_ultrasonicSensor" .. i)
        sonarReadings[i] = 0
    end
    motorLeft = sim.getObjectHandle("Pioneer_p3dx_leftMotor")
    motorRight = sim.getObjectHandle("Pioneer_p3dx_rightMotor")
    body = sim.getObjectHandle("Pioneer_p3dx")
    v0 = 3.0
    setPoint = 0.45
    p_gain, i_gain, d_gain = 6.0, 0.02, 3.0
    previousError = 0
    pastErrors = {0, 0, 0, 0, 0}
    integralCount = 1
    follow, avoid, wander = false, false, true
    -- the real ring: 8 front sonars from +90 to -90 degrees, 8 rear ones from -90 round to +90
    sonarAngles = {90, 50, 30, 10, -10, -30, -50, -90, -90, -130, -150, -170, 170, 150, 130, 90}
    file = io.open("sonar_map.csv", "w")
    file:write("x,y\n")
    drawing = sim.addDrawingObject(sim.drawing_points, 3, 0.0, -1, 50000)
    mode = ""
    hits = 0
end

function sysCall_sensing()
    local position = sim.getObjectPosition(body, -1)
    local g = sim.getObjectOrientation(body, -1)[3]
    for i = 1, 16, 1 do
        local res, dist = sim.readProximitySensor(usensors[i])
        if res > 0 then
            sonarReadings[i] = dist
            local a = math.rad(sonarAngles[i]) + g
            local x = position[1] + math.cos(a) * (dist + 0.2)
            local y = position[2] + math.sin(a) * (dist + 0.2)
            file:write(string.format("%.3f,%.3f\n", x, y))
            sim.addDrawingObjectItem(drawing, {x, y, position[3]})
            hits = hits + 1
        else
            sonarReadings[i] = 0
        end
    end
end

local function seen(i, limit)
    return sonarReadings[i] > 0 and sonarReadings[i] < limit
end

function setBehaviourFlags()
    if seen(4, 0.55) or seen(5, 0.55) or seen(3, 0.45) or seen(6, 0.45) then
        avoid, follow, wander = true, false, false
    elseif seen(8, 1.0) or seen(7, 1.0) or seen(9, 1.0) then
        avoid, follow, wander = false, true, false
    else
        avoid, follow, wander = false, false, true
    end
end

function followEdge()
    local side = 1.0
    if seen(8, 1.0) then side = sonarReadings[8] end
    if seen(7, 1.0) then side = math.min(side, sonarReadings[7] * math.cos(math.rad(40))) end
    error = setPoint - side   -- (a global called error, as in the report)
    integralCount = integralCount % 5 + 1
    pastErrors[integralCount] = error
    local integralSum = 0
    for k = 1, 5 do integralSum = integralSum + pastErrors[k] end
    local w = p_gain * error + i_gain * integralSum / 5 + d_gain * (error - previousError)
    previousError = error
    w = math.max(-2.0, math.min(2.0, w))
    vLeft = v0 - w
    vRight = v0 + w
end

function sysCall_actuation()
    setBehaviourFlags()
    vLeft, vRight = v0, v0
    local now
    if avoid then
        now = "avoid"
        vLeft, vRight = -0.5, 1.5   -- turn left, away from the wall ahead
    elseif follow then
        now = "follow"
        followEdge()
    else
        now = "wander"
        vLeft, vRight = v0, v0 * 0.8   -- drift right until a wall is found
    end
    if now ~= mode then
        print("behaviour", now, string.format("t=%.2f", sim.getSimulationTime()))
        mode = now
    end
    sim.setJointTargetVelocity(motorLeft, vLeft)
    sim.setJointTargetVelocity(motorRight, vRight)
end

function sysCall_cleanup()
    file:close()
    print("mapped", hits, "sonar hits")
end
