"""Bag I/O of rail-abs: rosbag2 (version 9, MCAP, zstd) through rosbags. No rclpy here.

``rail_abs_sim.bag.reindex`` (the ``reindex BAG_DIR`` command) makes a cut-off recording
complete again; it is not imported here.
"""

from .check import BagSummary, check_bag
from .errors import (
    BagCorruptError,
    BagError,
    BagExistsError,
    BagReadError,
    BagTopicError,
    BagWriteError,
    TopicMissingError,
)
from .reader import BagData, TopicSeries, read_bag
from .types import message_definition, typestore
from .writer import BagWriter, default_qos, qos_profile

__all__ = [
    "BagCorruptError",
    "BagData",
    "BagError",
    "BagExistsError",
    "BagReadError",
    "BagSummary",
    "BagTopicError",
    "BagWriteError",
    "BagWriter",
    "TopicMissingError",
    "TopicSeries",
    "check_bag",
    "default_qos",
    "message_definition",
    "qos_profile",
    "read_bag",
    "typestore",
]
