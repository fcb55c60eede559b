"""The one numba decorator used for every hot-path function.

``cache=True`` keeps the machine code on disk, so a second process pays no compilation;
``nogil=True`` lets the real-time loop run the step on its own thread. Setting the
environment variable ``NUMBA_DISABLE_JIT=1`` runs the very same code as plain Python.
"""

from numba import njit

jit = njit(cache=True, nogil=True, error_model="numpy")
