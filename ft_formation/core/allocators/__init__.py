"""
The allocator slot: virtual command ``v`` (what the controller computes) -> actuator commands.

An allocator method's ``read(section, key, model)`` validates the scenario's
``allocator`` section and returns its settings; ``build(settings, ctx)`` returns one
agent's allocator with ``allocate(v, t) -> u`` and ``size`` (number of actuators). The
actuator faults act on ``u``, after the allocation.
"""
