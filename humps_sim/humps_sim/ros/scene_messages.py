"""The scene of a crossing as ROS messages: ``visualization_msgs/MarkerArray`` and the head's
accelerations as ``geometry_msgs/Vector3Stamped``, both stamped with the run's simulated time.

Every marker carries its own pose in one fixed frame (``core.scene.SCENE_FRAME``), so no TF
is needed: Foxglove's 3D panel (and RViz) draw a MarkerArray in its frame as it is.  Each
frame of the scene replaces the previous one marker by marker (the same namespace and id;
``lifetime`` 0, kept until replaced).
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Vector3Stamped
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from humps_sim.core import scene

SCENE_TOPIC = "scene"
HEAD_ACCELERATIONS_TOPIC = "scene_head_accelerations"
MARKER_ARRAY_TYPE = "visualization_msgs/msg/MarkerArray"
HEAD_ACCELERATIONS_TYPE = "geometry_msgs/msg/Vector3Stamped"

_SHAPES = {"cube": Marker.CUBE, "cylinder": Marker.CYLINDER, "sphere": Marker.SPHERE,
           "line_strip": Marker.LINE_STRIP, "text": Marker.TEXT_VIEW_FACING}


def time_msg(time_ns: int) -> Time:
    return Time(sec=int(time_ns // 1_000_000_000), nanosec=int(time_ns % 1_000_000_000))


def stamp_ns(time_s: float, start_ns: int = 0) -> int:
    """A simulated time (s from the run's start) as a stamp, ``start_ns`` its origin."""
    return start_ns + int(round(time_s * 1e9))


def marker_array(frame: scene.SceneFrame, start_ns: int = 0) -> MarkerArray:
    """The frame's markers, stamped ``start_ns`` + its simulated time."""
    stamp = time_msg(stamp_ns(frame.time_s, start_ns))
    out = MarkerArray()
    for index, shape in enumerate(frame.markers):
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = scene.SCENE_FRAME
        m.ns = shape.name
        m.id = index
        m.type = _SHAPES[shape.shape]
        m.action = Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in
                                                                   shape.position_m)
        (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
         m.pose.orientation.w) = (float(v) for v in shape.orientation)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.size_m)
        m.color = ColorRGBA(r=float(shape.colour[0]), g=float(shape.colour[1]),
                            b=float(shape.colour[2]), a=float(shape.colour[3]))
        if shape.points_m is not None:
            m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in shape.points_m]
        m.text = shape.text
        out.markers.append(m)
    return out


def head_accelerations(crossing: scene.Crossing, sample: int,
                       start_ns: int = 0) -> Vector3Stamped:
    """The head's a_x (x: l_h phi'', the paper's) and a_z (z) at one output sample (m/s^2)."""
    msg = Vector3Stamped()
    msg.header.stamp = time_msg(stamp_ns(sample * crossing.sample_period_s, start_ns))
    msg.header.frame_id = scene.SCENE_FRAME
    msg.vector.x = float(crossing.head_horizontal_acceleration_mps2[sample])
    msg.vector.z = float(crossing.head_vertical_acceleration_mps2[sample])
    return msg
