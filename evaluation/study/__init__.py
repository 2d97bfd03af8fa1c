"""The reproduction study of issue 11: every claim of the paper measured on the three tasks.

The running half: ``records`` (the shared types), ``plan`` (the grids as ``RunSpec`` lists)
and ``checks`` (what a valid one is), ``worker`` (one run, in one process), ``version``
(the code version of the results), ``store`` (the SQLite results store), ``backends``
(a process pool, or Ray), ``progress`` and ``cli`` (``pfcbg-study --help``). The report
half: ``metrics``, ``bootstrap``, ``report``, ``figures``, ``claims``.
"""
