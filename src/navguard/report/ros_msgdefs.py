"""The ROS 2 message definitions that navguard's MCAP files carry, written out field by field.

An MCAP schema of encoding ``ros2msg`` is the type's definition followed by every type it
uses, each after a ``MSG: package/Type`` separator line; Foxglove and the ``mcap-ros2-support``
reader decode CDR messages with it. The fields below are those of ROS 2 (Kilted) ``.msg`` files
without their comments; ``tests/report/test_mcap_export.py`` compares them with the files that
the ROS 2 wheels install, where those are present. No ROS 2 installation is needed to export.
"""

from __future__ import annotations

import re

FIELDS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "std_msgs/String": "string data",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    "geometry_msgs/PoseWithCovariance": "geometry_msgs/Pose pose\nfloat64[36] covariance",
    "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular",
    "geometry_msgs/TwistWithCovariance": "geometry_msgs/Twist twist\nfloat64[36] covariance",
    "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\n"
                                      "geometry_msgs/Transform transform",
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms",
    "nav_msgs/Odometry": "std_msgs/Header header\nstring child_frame_id\n"
                         "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist",
    "sensor_msgs/LaserScan": "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n"
                             "float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n"
                             "float32[] ranges\nfloat32[] intensities",
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data",
    "sensor_msgs/RegionOfInterest": "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify",
    "sensor_msgs/CameraInfo": "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n"
                              "float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n"
                              "uint32 binning_y\nsensor_msgs/RegionOfInterest roi",
    "nav_msgs/MapMetaData": "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\n"
                            "geometry_msgs/Pose origin",
    "nav_msgs/OccupancyGrid": "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data",
}
"""Fields of each type, dependencies named in full (``package/Type``)."""

_SEPARATOR = "=" * 80


def _uses(datatype: str) -> list[str]:
    """The message types ``datatype``'s fields use, directly."""
    out = []
    for line in FIELDS[datatype].splitlines():
        base = re.sub(r"\[.*\]$", "", line.split()[0])
        if "/" in base:
            out.append(base)
    return out


def msgdef(datatype: str) -> str:
    """The ``ros2msg`` schema text of ``datatype`` (``package/Type`` or ``package/msg/Type``): its
    fields, then each type it uses once, as rosbag2 writes it."""
    datatype = datatype.replace("/msg/", "/")
    if datatype not in FIELDS:
        raise KeyError(f"no definition for {datatype!r}; known: {', '.join(sorted(FIELDS))}")
    order: list[str] = []
    todo = _uses(datatype)
    while todo:
        dep = todo.pop(0)
        if dep not in order:
            order.append(dep)
            todo.extend(_uses(dep))
    parts = [FIELDS[datatype]] + [f"{_SEPARATOR}\nMSG: {dep}\n{FIELDS[dep]}" for dep in order]
    return "\n".join(parts) + "\n"
