"""
The controller slot: one module per control law, registered by name (``core/registry.py``).

Every controller module defines a ``read(section, key, ctx)`` that validates the
scenario's ``controller`` section against a ``base.LoadContext`` and returns a
``base.ControllerConfig``, and a ``build(config, ctx)`` that makes one agent's
``base.Controller`` from a ``base.AgentContext``. ``AgentCore`` calls only the
``base.Controller`` interface.
"""
