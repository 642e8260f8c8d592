"""Writes a deployment folder as a ROS 1 bag with the real writer (Debian's python3-rosbag).

usage: /usr/bin/python3 write_ros1.py <deployment> <out.bag> [none|bz2|lz4 [parts]]
With parts > 1 the run is split in time into <out>_0.bag, <out>_1.bag, ... (a split bag).
"""
import sys

import genpy
import genpy.dynamic
import rosbag
from geometry_msgs.msg import Twist
from sensor_msgs.msg import CameraInfo, Image, Imu
from std_msgs.msg import Float64

import deployment_messages as dm

ROS1_HEADER = "uint32 seq\ntime stamp\nstring frame_id\n"


def tagread_class():
    text = dm.DEFS["pipescan_test/TagRead"] + dm.SEP + "MSG: std_msgs/Header\n" + ROS1_HEADER
    return genpy.dynamic.generate_dynamic("pipescan_test/TagRead", text)["pipescan_test/TagRead"]


def tfmessage_class():
    text = dm.DEFS["tf2_msgs/TFMessage"]
    for t in ("geometry_msgs/TransformStamped", "geometry_msgs/Transform", "geometry_msgs/Vector3",
              "geometry_msgs/Quaternion"):
        text += dm.SEP + "MSG: " + t + "\n" + dm.DEFS[t]
    text += dm.SEP + "MSG: std_msgs/Header\n" + ROS1_HEADER
    return genpy.dynamic.generate_dynamic("tf2_msgs/TFMessage", text)


def ros_time(ns):
    return genpy.Time(ns // 1000000000, ns % 1000000000)


def message(m, TagRead, tf_types):
    v, t = m["value"], ros_time(m["ns"])
    kind = m["kind"]
    if kind == "tf":
        msg = tf_types["tf2_msgs/TFMessage"]()
        for tr in v:
            s = tf_types["geometry_msgs/TransformStamped"]()
            s.header.stamp = t
            s.header.frame_id = tr["parent"]
            s.child_frame_id = tr["child"]
            s.transform.translation.x, s.transform.translation.y, s.transform.translation.z = (float(x) for x in tr["t"])
            (s.transform.rotation.x, s.transform.rotation.y, s.transform.rotation.z,
             s.transform.rotation.w) = (float(x) for x in tr["q"])
            msg.transforms.append(s)
        return msg
    if kind == "image":
        data, w, h, enc, step, big = dm.read_png(v)
        msg = Image(height=h, width=w, encoding=enc, is_bigendian=1 if big else 0, step=step, data=data)
        msg.header.stamp = t
        return msg
    if kind == "info":
        msg = CameraInfo(height=v["h"], width=v["w"], distortion_model="plumb_bob", D=list(v["D"]), K=list(v["K"]),
                         R=list(v["R"]), P=list(v["P"]))
        msg.header.stamp = t
        msg.header.frame_id = v["frame_id"]
        return msg
    if kind in ("encoder", "laser"):
        return Float64(data=float(v[1]))
    if kind == "cmd":
        msg = Twist()
        msg.linear.x = float(v[1])
        return msg
    if kind == "imu":
        msg = Imu()
        msg.header.stamp = t
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = dm.quaternion(float(v[1]), float(v[2]))
        return msg
    msg = TagRead(epc=v[1], antenna=int(v[2]), rssi=float(v[3]), phase=float(v[4]),
                  frequency=float(v[5]) if len(v) > 5 and v[5] else float("nan"))
    msg.header.stamp = t
    return msg


def main():
    dep, out = sys.argv[1], sys.argv[2]
    compression = sys.argv[3] if len(sys.argv) > 3 else "none"
    parts = int(sys.argv[4]) if len(sys.argv) > 4 else 1
    TagRead = tagread_class()
    tf_types = tfmessage_class()
    msgs = dm.messages(dep, dm.DEFAULT_TOPICS)
    for p in range(parts):
        name = out if parts == 1 else out[:-4] + "_%d.bag" % p
        with rosbag.Bag(name, "w", compression=compression) as bag:
            for m in msgs[p * len(msgs) // parts:(p + 1) * len(msgs) // parts]:
                # The receive time is the stamp: messages without a header (Float64, Twist) keep theirs.
                bag.write(m["topic"], message(m, TagRead, tf_types), ros_time(m["ns"]))


if __name__ == "__main__":
    main()
