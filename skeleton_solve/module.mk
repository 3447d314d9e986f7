# SPDX-License-Identifier: MIT
# skeleton_solve/: LAPACKE (dgesvd) for the factorization of eq 2.40; Debian's liblapacke-dev
# and libopenblas-dev (scripts/deps.d/skeleton_solve.txt). OpenBLAS is asked for one thread:
# the matrices are 5 x t, far below what threading pays for, and the machine is shared.
LDLIBS += -llapacke -lopenblas
