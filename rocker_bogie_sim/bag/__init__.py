"""rosbag2 bags (MCAP or sqlite3) written and read with rosbags: no rclpy here.

- :mod:`.types`: a rosbags typestore with the project's custom types registered from the
  rocker_bogie_msgs ``.msg`` texts found at run time (installed share directory, else the
  source tree), and the table of the plant's topics.
- :mod:`.convert`: any message object (an rclpy message, a dataclass) to rosbags' classes,
  field by field, driven by the typestore's field definitions.
- :mod:`.writer`: :class:`BagWriter`, splits by size or duration, flushes regularly (so a
  killed writer leaves readable chunks) and writes one metadata.yaml for all the files.
- :mod:`.reader`: a tolerant reader of both storages that reads what it can of a truncated
  or corrupt bag and says how much.
- :mod:`.offline`: the plant's topics from an offline ``simulate`` run.
"""
