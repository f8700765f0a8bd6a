"""What a sweep's episodes say: the tidy table of every planned job
(``episodes``), the statistics on it (``stats``, ``groups``, ``paired``)
and the paper's claims tested on many drawn layouts (``paper_claims``).
Read by the commands ``research.aggregate`` and ``research.claims``; reads
run directories only."""
