"""Bag I/O of rail-abs: rosbag2 (version 9, MCAP, zstd) through rosbags. No rclpy here."""

from .errors import BagError, BagExistsError, BagReadError, BagWriteError, TopicMissingError
from .reader import BagData, TopicSeries, read_bag
from .types import message_definition, typestore
from .writer import BagWriter, default_qos, qos_profile

__all__ = [
    "BagData",
    "BagError",
    "BagExistsError",
    "BagReadError",
    "BagWriteError",
    "BagWriter",
    "TopicMissingError",
    "TopicSeries",
    "default_qos",
    "message_definition",
    "qos_profile",
    "read_bag",
    "typestore",
]
