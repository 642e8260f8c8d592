"""Writes a deployment folder's messages as ROS 2 CDR records for write_mcap.mjs.

usage: /usr/bin/python3 write_cdr_dump.py <deployment> <out.dump> [compressed-rgb|ros1]
Each record: u32 length + JSON {topic, type, ns, definition, schema_encoding, message_encoding},
u32 length + the message bytes: CDR (ros2msg schemas), or with `ros1` ROS 1 serialisation by
genpy (python3-rosbag's) with ros1msg schemas, as ROS 1 data recorded to MCAP.
"""
import io
import json
import struct
import sys

import deployment_messages as dm


def main():
    dep, out = sys.argv[1], sys.argv[2]
    mode = sys.argv[3] if len(sys.argv) > 3 else ""
    if mode == "ros1":
        import write_ros1
        types = (write_ros1.tagread_class(), write_ros1.tfmessage_class())
    with open(out, "wb") as f:
        for m in dm.messages(dep, dm.DEFAULT_TOPICS):
            if mode == "ros1":
                msg = write_ros1.message(m, *types)
                buf = io.BytesIO()
                msg.serialize(buf)
                data = buf.getvalue()
                head = dict(type=msg._type, definition=msg._full_text, schema_encoding="ros1msg", message_encoding="ros1")
            else:
                type_, data = dm.cdr_bytes(m, compressed_rgb=mode == "compressed-rgb")
                head = dict(type=dm.ros2_type(type_), definition=dm.ros2_definition(type_), schema_encoding="ros2msg",
                            message_encoding="cdr")
            head.update(topic=m["topic"], ns=str(m["ns"]))
            head = json.dumps(head).encode()
            f.write(struct.pack("<I", len(head)) + head + struct.pack("<I", len(data)) + data)


if __name__ == "__main__":
    main()
