"""Lab records: readers of the lab's files (``readers``) and their processing as ISRM / EN 12390 practice
(``processing``) with the flags of each record (``checks``, ``plausibility``), and one curve plot per mix
(``plots``)."""
