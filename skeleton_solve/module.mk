# SPDX-License-Identifier: MIT
# skeleton_solve/: LAPACKE (dgesvd) for the factorization of eq 2.40; Debian's liblapacke-dev
# and libopenblas-dev (scripts/deps.d/skeleton_solve.txt). --as-needed: only programs that call
# the solver load LAPACK (OpenBLAS starts a thread pool when loaded, which the daemon and the
# other tools have no use for).
LDLIBS += -Wl,--as-needed -llapacke -lopenblas -Wl,--no-as-needed
