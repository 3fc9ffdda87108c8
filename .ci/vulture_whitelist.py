"""Names vulture (``vulture src .ci/vulture_whitelist.py --min-confidence 80``) may not flag.

Each is used although vulture cannot see it: say why on its line.
"""
# argparse calls Action.__call__(parser, namespace, values, option_string) by position
option_string  # unused variable (src/dualkin/cli/axes.py:38)
# a keyword of ChainCalibration._build that fit.py passes (kept for the calibration's owner to use or drop)
nominal_S  # unused variable (src/dualkin/estimate/calibration/result.py)
