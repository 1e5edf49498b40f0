"""Running a plan through the HAL: the executor, its journal, the archive folder."""
