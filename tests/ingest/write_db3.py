"""Writes a deployment folder as a ROS 2 sqlite3 bag (.db3), rosbag2's schema, CDR messages.

usage: /usr/bin/python3 write_db3.py <deployment> <out.db3>
Only the RFID reader's own type gets a message_definitions row (ROS 2 Iron's table): ingest
reads the common types by its built-in definitions, as for a bag of an older release.
"""
import sqlite3
import sys

import deployment_messages as dm


def main():
    dep, out = sys.argv[1], sys.argv[2]
    db = sqlite3.connect(out)
    db.executescript("""
        CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
        CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL, metadata TEXT NOT NULL);
        CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                            serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                            type_description_hash TEXT NOT NULL);
        CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL, encoding TEXT NOT NULL,
                                         encoded_message_definition TEXT NOT NULL, type_description_hash TEXT NOT NULL);
        CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL,
                              data BLOB NOT NULL);
        CREATE INDEX timestamp_idx ON messages (timestamp ASC);
    """)
    db.execute("INSERT INTO schema VALUES (4, 'iron')")
    topics = {}
    for m in dm.messages(dep, dm.DEFAULT_TOPICS):
        type_, data = dm.cdr_bytes(m)
        if m["topic"] not in topics:
            topics[m["topic"]] = len(topics) + 1
            db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '', '')",
                       (topics[m["topic"]], m["topic"], dm.ros2_type(type_)))
            if type_ == "pipescan_test/TagRead":
                db.execute("INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, "
                           "type_description_hash) VALUES (?, 'ros2msg', ?, '')",
                           (dm.ros2_type(type_), dm.ros2_definition(type_)))
        db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)", (topics[m["topic"]], m["ns"], data))
    db.commit()
    db.close()


if __name__ == "__main__":
    main()
