"""Topic names (relative, so a namespace or remap moves them all) and their meaning.

See docs/topics.md for types, frames and rates. Names are relative: a node started with
``--ros-args -r __ns:=/robot1`` publishes ``/robot1/sonar/front``.
"""

CLOCK = "/clock"

# Simulator outputs (raw sensors).
SONAR_PREFIX = "sonar/"           # sonar/<name>: sensor_msgs/Range
HEADING = "heading"               # sensor_msgs/Imu, orientation from the compass
WHEEL_TICKS = "wheel_ticks"       # sensor_msgs/JointState, position = cumulative ticks
ODOM = "odom"                     # nav_msgs/Odometry from wheel ticks
GROUND_TRUTH = "ground_truth"     # geometry_msgs/PoseStamped, frame "map"
SIM_STATUS = "sim/status"         # diagnostic_msgs/DiagnosticStatus: collisions, battery...
SIM_MARKS = "sim/marks"           # diagnostic_msgs/DiagnosticStatus: waypoint marks, total, score
SIM_EVENTS = "sim/events"         # std_msgs/String: run-log lines ("entered waypoint 3, mark 0.82")
SIM_SCENE = "sim/scene"           # std_msgs/String (JSON), latched: walls, waypoints, start, robot geometry
MARKERS_WORLD = "markers/world"   # visualization_msgs/MarkerArray, latched, frame "map": walls, waypoints, start
MARKERS_ROBOT = "markers/robot"   # visualization_msgs/MarkerArray, frame "map": footprint, heading, sonar cones

# Mapping (a mapper node's output, drawn by the view when present).
MAP = "map"                       # nav_msgs/OccupancyGrid, frame "map"

# Simulator input.
CMD_VEL = "cmd_vel"               # geometry_msgs/Twist

# Filter outputs: filtered/<raw name>, same type, stamp and frame as the raw message.
FILTERED_PREFIX = "filtered/"

# Lockstep protocol (docs/lockstep.md).
LOCKSTEP_TICK = "lockstep/tick"   # std_msgs/Header from the sim: stamp = tick time
FILTERS_TICK = "filters/tick"     # std_msgs/Header from the filter node, same stamp
LOCKSTEP_ACK = "lockstep/ack"     # std_msgs/Header from each participant

# Control outputs.
CONTROL_STATE = "control/state"   # std_msgs/String, "task_index task_name state"
VREP_DRAWING = "vrep/drawing"     # sensor_msgs/PointCloud2, frame "map": points a program drew
CONTROL_RESULT = "control/result"  # std_msgs/String (JSON), once, when the scenario ends


def sonar(name: str) -> str:
    """Raw sonar topic for a sonar name, e.g. ``sonar('front') == 'sonar/front'``."""
    return SONAR_PREFIX + name


def filtered(raw_topic: str) -> str:
    """Filtered twin of a raw topic, e.g. ``filtered('sonar/front') == 'filtered/sonar/front'``."""
    return FILTERED_PREFIX + raw_topic.lstrip("/")
