"""Writes a deployment folder's messages as ROS 2 CDR records for write_mcap.mjs.

usage: /usr/bin/python3 write_cdr_dump.py <deployment> <out.dump> [compressed-rgb]
Each record: u32 length + JSON {topic, type, ns, definition}, u32 length + the CDR bytes.
"""
import json
import struct
import sys

import deployment_messages as dm


def main():
    dep, out = sys.argv[1], sys.argv[2]
    compressed = len(sys.argv) > 3 and sys.argv[3] == "compressed-rgb"
    with open(out, "wb") as f:
        for m in dm.messages(dep, dm.DEFAULT_TOPICS):
            type_, data = dm.cdr_bytes(m, compressed_rgb=compressed)
            head = json.dumps(dict(topic=m["topic"], type=dm.ros2_type(type_), ns=str(m["ns"]),
                                   definition=dm.ros2_definition(type_))).encode()
            f.write(struct.pack("<I", len(head)) + head + struct.pack("<I", len(data)) + data)


if __name__ == "__main__":
    main()
