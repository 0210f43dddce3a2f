"""Student stubs: one module per BotLab component, mirroring `mbot_lab/`.

Fill in a function, then run the stack with your version: ``mbot-lab ... --student slam.action_model``
(or ``--student all``, or a ``[components]`` table in mbot-lab.toml). Each stub's docstrings state
the maths with the report's equation numbers, the shapes and the units.
"""
