"""The runtime of the slider-crank system's nodes: what drives every node of a process.

A node here is a :class:`~sc_runtime.component.Component`: it declares its parameters, hot
subscriptions, lock-step waits and real-time timers, and reacts to messages; it owns no loop.
:class:`~sc_runtime.executor.HotExecutor` drives every component of a process, in every
deployment (one node per process, or several composed in one); :mod:`sc_runtime.process` is
the ``main()`` of every node executable and of the component container.
"""
