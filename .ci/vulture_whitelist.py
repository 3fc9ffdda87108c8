"""Names vulture (``vulture src .ci/vulture_whitelist.py --min-confidence 80``) may not flag.

Each is used although vulture cannot see it: say why on its line.
"""
# argparse calls Action.__call__(parser, namespace, values, option_string) by position
option_string  # unused variable (src/dualkin/cli/axes.py:38)
