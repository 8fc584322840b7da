"""Whether an interrupted run is past the point where a further interrupt could cost it its rows.

The command line raises the first Ctrl-C or SIGTERM as an exception (``cli._on_interrupt``).
Once the code that caught it is gathering and writing what the run did, a second one is
noted instead of raised: raised, it could land in the first instruction of any handler and
lose that write. Before that point it is raised as usual (the first may have been lost: an
interrupt that lands in a finalizer cannot propagate).

:data:`holding` is set by a plain module-attribute store, which no interrupt can split, as the
first statement of such a handler (``cosim.loop.run``, ``cli.cmd_run``); the command line
clears it when a command starts.
"""

#: True from the moment an interrupted run's rows are being gathered and written
holding = False
