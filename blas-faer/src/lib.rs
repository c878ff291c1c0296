//! Fortran BLAS/LAPACK symbols implemented on faer (work in progress).
