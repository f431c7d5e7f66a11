"""Recording runs as rosbag2 MCAP bags without rosbag2: schemas, writer, reader, recovery.

Core code: no ROS import. Message definitions and type hashes come from the ``share/``
folders that the message packages install (``<prefix>/share/<pkg>/msg/<Type>.msg|.json``).
"""
