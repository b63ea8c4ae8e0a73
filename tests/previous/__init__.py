"""The implementation before the compiled engine (commit f9e4e7a), frozen as an oracle.

The plants, control laws, references, disturbances and the runner's loop exactly as they
were in numpy, so that tests can hold the compiled kernels of ``armftc.engine`` to the
trajectories users had, and benchmarks can time the two in the same run. Nothing in the
package imports this; do not edit it except to follow an API rename.
"""
