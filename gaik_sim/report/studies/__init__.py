"""The report's studies: the numbers, computed apart from how they are shown."""
