"""rosbag2-compatible MCAP bags, written and read without ROS.

A bag is a directory ``<dir>/`` holding ``<name>_0.mcap`` (profile ``ros2``; schemas
``pkg/msg/Type`` in ``ros2msg`` encoding; channels in ``cdr`` with the rosbag2 channel metadata
``offered_qos_profiles`` and ``topic_type_hash``; zstd-compressed chunks) and a rosbag2
``metadata.yaml`` (version 9). Split as rosbag2 splits (by size or duration), it holds
``<name>_0.mcap``, ``<name>_1.mcap`` ..., each a complete MCAP file with every schema and channel,
all listed in ``metadata.yaml`` (``relative_file_paths`` and ``files`` with each file's start,
duration and message count).

Crash safety
------------
:class:`BagWriter` keeps the file valid at every checkpoint: every ``flush_interval_s`` it closes
the open chunk, writes the new chunks followed by a provisional ``DataEnd`` + summary (schemas,
channels, statistics, chunk indexes, built from the writer's own bookkeeping) + ``Footer`` + magic
in one ``pwrite``, ``fsync``s, and replaces ``metadata.yaml`` atomically with the counts so far.
The next checkpoint overwrites that provisional trailer; :meth:`BagWriter.close` writes mcap's own
summary. A writer killed at any moment therefore leaves a bag that ``rosbags`` (which needs the
chunk indexes when log times are out of order, as the recorder's are) and the ``mcap`` readers
open, holding everything up to the last checkpoint. :func:`read_bag` also
salvages a file cut at an arbitrary byte (it stops at the first unreadable record and warns).

Modules: :mod:`.qos` (offered QoS profiles), :mod:`.writer` with :mod:`.checkpoint` (the MCAP
summary built at each checkpoint) and :mod:`.metadata` (metadata.yaml), :mod:`.reader`, :mod:`.records`
(the linear, salvaging read), :mod:`.indexed` (a closed bag's wanted messages through its indexes) and
:mod:`.summary`. Every public name is importable from here.
"""

from .layout import METADATA_FILE, BagWarning, Compression
from .metadata import bag_custom_data
from .qos import QOS_DEFAULT, QOS_LATCHED, Qos, qos_yaml
from .reader import RawMessage, read_bag, read_bag_raw
from .summary import BagSummary, TopicSummary, bag_summary, indexed_bag_summary
from .writer import BagWriter

__all__ = ["METADATA_FILE", "BagWarning", "BagSummary", "BagWriter", "Compression", "QOS_DEFAULT", "QOS_LATCHED",
           "Qos", "RawMessage", "TopicSummary", "bag_custom_data", "bag_summary", "indexed_bag_summary", "qos_yaml",
           "read_bag", "read_bag_raw"]
