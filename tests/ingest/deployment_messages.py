"""A deployment folder (docs/layout.md) as the ROS messages a robot would have recorded.

Shared by the bag writers of tests/ingest: every row of the CSV logs, every frame and the
calibration become messages with nanosecond stamps (the clock starts at 08:00 UTC of
deployment.yml's date). Frames are decoded by a small PNG reader (8/16-bit grey and RGB, what
pipesim writes); CDR bytes (ROS 2) are packed here, ROS 1 bytes by the writers' own libraries.
"""
import calendar
import csv
import os
import re
import struct
import zlib
from decimal import Decimal

import numpy as np

SEP = "=" * 80 + "\n"
DEFS = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/Float64": "float64 data\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
    "sensor_msgs/Image": "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n"
                         "uint8 is_bigendian\nuint32 step\nuint8[] data\n",
    "sensor_msgs/CompressedImage": "std_msgs/Header header\nstring format\nuint8[] data\n",
    "sensor_msgs/RegionOfInterest": "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
    "sensor_msgs/CameraInfo": "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n"
                              "float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n"
                              "uint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
    "sensor_msgs/Imu": "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
                       "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
                       "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
                       "float64[9] linear_acceleration_covariance\n",
    "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\n"
                                      "geometry_msgs/Transform transform\n",
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
    # A UHF reader's own message: ingest decodes it by field name from this text.
    "pipescan_test/TagRead": "std_msgs/Header header\nstring epc\nuint8 antenna\nfloat64 rssi\nfloat64 phase\n"
                             "float64 frequency\n",
}


def ros2_definition(name):
    """The ros2msg text of `name`: its fields, then every nested type under a MSG: line."""
    seen, order, todo = set(), [], [name]
    while todo:
        t = todo.pop(0)
        if t in seen:
            continue
        seen.add(t)
        order.append(t)
        for line in DEFS[t].splitlines():
            ft = re.sub(r"\[.*\]", "", line.split()[0])
            if "/" in ft:
                todo.append(ft)
    text = DEFS[name]
    for t in order[1:]:
        text += SEP + "MSG: " + t + "\n" + DEFS[t]
    return text


def ros2_type(name):
    pkg, msg = name.split("/")
    return pkg + "/msg/" + msg


class Cdr:
    """Little-endian CDR with the 4-byte encapsulation header; alignment from its end."""

    def __init__(self):
        self.b = bytearray(b"\x00\x01\x00\x00")

    def align(self, n):
        while (len(self.b) - 4) % n:
            self.b.append(0)

    def put(self, fmt, v):
        self.align(struct.calcsize(fmt))
        self.b += struct.pack("<" + fmt, v)

    def string(self, s):
        raw = s.encode() + b"\x00"
        self.put("I", len(raw))
        self.b += raw

    def seq_bytes(self, data):
        self.put("I", len(data))
        self.b += data

    def doubles(self, vals, with_count):
        if with_count:
            self.put("I", len(vals))
        for v in vals:
            self.put("d", float(v))

    def header(self, ns, frame_id):
        self.put("i", ns // 1000000000)
        self.put("I", ns % 1000000000)
        self.string(frame_id)


def read_png(path):
    """Pixels of a non-interlaced 8/16-bit grey or 8-bit RGB PNG: (array, encoding)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat, w = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert interlace == 0 and colour in (0, 2) and depth in (8, 16), path
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    ch = 1 if colour == 0 else 3
    bpp = ch * depth // 8
    stride = w * bpp
    raw = zlib.decompress(idat)
    out = bytearray(h * stride)
    prev = bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[x] = (line[x] + pr) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    if depth == 16:
        return bytes(out), w, h, "mono16", stride, True  # PNG is big-endian
    return bytes(out), w, h, ("mono8" if ch == 1 else "rgb8"), stride, False


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def opencv_matrix(text, key):
    m = re.search(key + r": !!opencv-matrix\s+rows: (\d+)\s+cols: (\d+)\s+dt: d\s+data: \[([^\]]*)\]", text)
    rows, cols = int(m.group(1)), int(m.group(2))
    return np.array([float(v) for v in m.group(3).replace("\n", " ").split(",")]).reshape(rows, cols)


def yaml_int(text, key):
    return int(re.search(r"^" + key + r": (\d+)", text, re.M).group(1))


def camera_infos(dep):
    """CameraInfo of left, right, rgb from calib/stereo.yml: the pair rectified so that the
    baseline lies along x (R1 from the baseline's direction, R2 = R1 R^T)."""
    text = open(os.path.join(dep, "calib/stereo.yml")).read()
    K1, K2, K3 = (opencv_matrix(text, k) for k in ("K1", "K2", "K3"))
    D1, D2, D3 = (opencv_matrix(text, k).ravel() for k in ("D1", "D2", "D3"))
    R, T = opencv_matrix(text, "R"), opencv_matrix(text, "T").ravel()
    b = -R.T @ T
    e1 = b / np.linalg.norm(b)
    e2 = np.cross([0.0, 0.0, 1.0], e1)
    e2 /= np.linalg.norm(e2)
    e3 = np.cross(e1, e2)
    R1 = np.array([e1, e2, e3])
    R2 = R1 @ R.T
    B_m = np.linalg.norm(b) / 1000.0
    fx = K1[0, 0]
    P1 = np.array([[fx, 0, K1[0, 2], 0], [0, fx, K1[1, 2], 0], [0, 0, 1, 0]])
    P2 = P1.copy()
    P2[0, 3] = -fx * B_m
    w, h = yaml_int(text, "image_width"), yaml_int(text, "image_height")
    rw, rh = yaml_int(text, "rgb_width"), yaml_int(text, "rgb_height")
    P3 = np.hstack([K3, np.zeros((3, 1))])
    return [
        dict(w=w, h=h, D=D1, K=K1.ravel(), R=R1.ravel(), P=P1.ravel()),
        dict(w=w, h=h, D=D2, K=K2.ravel(), R=R2.ravel(), P=P2.ravel()),
        dict(w=rw, h=rh, D=D3, K=K3.ravel(), R=np.eye(3).ravel(), P=P3.ravel()),
    ]


FRAMES = ["left_optical", "right_optical", "rgb_optical"]


def rotation_quaternion(R):
    """(x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = np.trace(R)
    if t > 0:
        s = 2 * np.sqrt(1 + t)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * np.sqrt(1 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = s / 4
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    q[3] = (R[k, j] - R[j, k]) / s
    return tuple(q)


def camera_transforms(dep):
    """/tf_static of the rig: each camera's optical frame in the left one's (X_left = R X_cam + t, m)."""
    text = open(os.path.join(dep, "calib/stereo.yml")).read()
    out = []
    for i, (Rk, Tk) in ((1, ("R", "T")), (2, ("R3", "T3"))):
        R, T = opencv_matrix(text, Rk), opencv_matrix(text, Tk).ravel()
        out.append(dict(parent=FRAMES[0], child=FRAMES[i], t=(-R.T @ T) / 1000.0, q=rotation_quaternion(R.T)))
    return out


def quaternion(roll_deg, pitch_deg):
    """pipescan's roll/pitch (roll: up turning right; pitch: nose up) in REP-103 body axes."""
    r = np.radians(roll_deg) / 2
    p = -np.radians(pitch_deg) / 2  # REP-103 pitch is nose down
    return (np.sin(r) * np.cos(p), np.cos(r) * np.sin(p), -np.sin(r) * np.sin(p), np.cos(r) * np.cos(p))


def start_ns(dep):
    date = re.search(r'^date: "(\d+)-(\d+)-(\d+)"', open(os.path.join(dep, "deployment.yml")).read(), re.M)
    y, m, d = (int(v) for v in date.groups())
    return calendar.timegm((y, m, d, 8, 0, 0)) * 1000000000


def stamp(t0, cell):
    return t0 + int((Decimal(cell) * 1000000000).to_integral_value())


def messages(dep, topics):
    """Every message of the deployment, in time order: dicts with topic, type, ns, kind, value."""
    t0 = start_ns(dep)
    out = []
    frames = os.path.join(dep, "frames/frames.csv")
    if os.path.exists(frames):
        for i, info in enumerate(camera_infos(dep)):
            info["frame_id"] = FRAMES[i]
            out.append(dict(topic=topics["info"][i], type="sensor_msgs/CameraInfo", ns=t0, kind="info", value=info))
        out.append(dict(topic="/tf_static", type="tf2_msgs/TFMessage", ns=t0, kind="tf", value=camera_transforms(dep)))
        for row in read_csv(frames)[1]:
            ns = stamp(t0, row[1])
            for i, cam in enumerate(("left", "right", "rgb")):
                path = os.path.join(dep, "frames", cam, "%06d.png" % int(row[0]))
                if os.path.exists(path):
                    out.append(dict(topic=topics["image"][i], type="sensor_msgs/Image", ns=ns, kind="image", value=path))
    logs = [("odometry/encoder.csv", "encoder", "std_msgs/Float64"), ("odometry/laser.csv", "laser", "std_msgs/Float64"),
            ("odometry/cmd.csv", "cmd", "geometry_msgs/Twist"), ("odometry/imu.csv", "imu", "sensor_msgs/Imu"),
            ("rfid/reads.csv", "rfid", "pipescan_test/TagRead")]
    for rel, kind, type_ in logs:
        path = os.path.join(dep, rel)
        if not os.path.exists(path):
            continue
        for row in read_csv(path)[1]:
            out.append(dict(topic=topics[kind], type=type_, ns=stamp(t0, row[0]), kind=kind, value=row))
    out.sort(key=lambda m: m["ns"])  # stable: frames keep left, right, rgb
    return out


def cdr_bytes(m, compressed_rgb=False):
    """The ROS 2 (CDR) serialisation of one message from messages(); (type, bytes)."""
    c, v, ns = Cdr(), m["value"], m["ns"]
    kind = m["kind"]
    if kind == "image":
        if compressed_rgb and m["topic"].find("rgb") >= 0:
            c.header(ns, "rgb")
            c.string("png")
            c.seq_bytes(open(v, "rb").read())
            return "sensor_msgs/CompressedImage", bytes(c.b)
        data, w, h, enc, step, big = read_png(v)
        c.header(ns, "camera")
        c.put("I", h)
        c.put("I", w)
        c.string(enc)
        c.put("B", 1 if big else 0)
        c.put("I", step)
        c.seq_bytes(data)
        return m["type"], bytes(c.b)
    if kind == "tf":
        c.put("I", len(v))
        for tr in v:
            c.header(ns, tr["parent"])
            c.string(tr["child"])
            c.doubles(list(tr["t"]) + list(tr["q"]), False)
        return m["type"], bytes(c.b)
    if kind == "info":
        c.header(ns, v["frame_id"])
        c.put("I", v["h"])
        c.put("I", v["w"])
        c.string("plumb_bob")
        c.doubles(v["D"], True)
        c.doubles(v["K"], False)
        c.doubles(v["R"], False)
        c.doubles(v["P"], False)
        for _ in range(2):
            c.put("I", 0)
        for _ in range(4):
            c.put("I", 0)
        c.put("B", 0)
        return m["type"], bytes(c.b)
    if kind in ("encoder", "laser"):
        c.put("d", float(v[1]))
    elif kind == "cmd":
        c.doubles([float(v[1]), 0, 0, 0, 0, 0], False)
    elif kind == "imu":
        c.header(ns, "imu")
        c.doubles(quaternion(float(v[1]), float(v[2])), False)
        c.doubles([0] * 9 + [0] * 3 + [0] * 9 + [0] * 3 + [0] * 9, False)
    elif kind == "rfid":
        c.header(ns, "reader")
        c.string(v[1])
        c.put("B", int(v[2]))
        c.put("d", float(v[3]))
        c.put("d", float(v[4]))
        c.put("d", float(v[5]) if len(v) > 5 and v[5] else float("nan"))
    return m["type"], bytes(c.b)


DEFAULT_TOPICS = dict(info=["/stereo/left/camera_info", "/stereo/right/camera_info", "/rgb/camera_info"],
                      image=["/stereo/left/image_raw", "/stereo/right/image_raw", "/rgb/image_raw"],
                      encoder="/wheel/encoder", laser="/laser/distance", cmd="/cmd_vel", imu="/imu/data",
                      rfid="/rfid/reads")
