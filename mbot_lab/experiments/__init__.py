"""The report's experiments, one function each, above the sources and the stack.

A command, a bench, a grader stage and the report are thin shells over these functions, so a figure
means the same thing wherever it is printed. Each takes a `mbot_lab.components.Registry` (the
student's components or the reference) and returns plain data: numbers, arrays, dicts.
"""
