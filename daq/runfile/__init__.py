"""One HDF5 file per run: schema.py (the layout), writer.py (crash-safe, SWMR), reader.py.

One HDF5 file per run: the crash-safe writer and the reader.

The schema, and how gaps, incomplete runs and files being written look to a reader, is
documented in docs/runfile.md. In short:

- A run is written as ``NAME.h5.partial`` in HDF5 SWMR mode (single writer, many
  readers), so a reader can open it while it grows and a writer killed at any moment
  leaves a consistent file. A run closed as complete is renamed to ``NAME.h5``; any
  ``.h5.partial`` file is a run that did not complete.
- Samples carry a sequence number (``/seq``). Missing samples are absent from the file
  and listed in ``/gaps``; nothing is ever interpolated.
- Buffered samples reach the file (flushed and fsynced) at least every
  ``flush_interval_s`` (0.5 s), from a background thread, whether or not more data come.
"""

from daq.runfile.reader import RunFile
from daq.runfile.schema import (
    EVENT_DTYPE,
    GAP_DTYPE,
    MESSAGE_BYTES,
    PARTIAL_SUFFIX,
    SCHEMA_VERSION,
    TRUNCATION_MARK,
    ChannelInfo,
    RestWindow,
    RunFileError,
    TimeGridError,
    checked_samples,
    sequence_numbers,
    software_versions,
    utc_iso,
)
from daq.runfile.writer import RunWriter, write_run

__all__ = [
    "EVENT_DTYPE", "GAP_DTYPE", "MESSAGE_BYTES", "TRUNCATION_MARK", "PARTIAL_SUFFIX", "SCHEMA_VERSION",
    "ChannelInfo", "RestWindow", "RunFile", "RunFileError", "RunWriter", "TimeGridError", "checked_samples",
    "sequence_numbers", "software_versions", "utc_iso", "write_run",
]
