"""A Dask worker preload for the crash test: this worker skips brdfkit's libLLVM probe and loads the
library named by BRDFKIT_TEST_LLVM (Debian's LLVM 15, on which Dr.Jit 1.5 aborts in its first
kernel) — the failure brdfkit's backend exists to avoid, reproduced on purpose."""

import os

from brdfkit import backend

_lib = os.environ["BRDFKIT_TEST_LLVM"]
os.environ[backend.LLVM_ENV] = _lib
backend._choice = backend.BackendChoice("llvm_ad_rgb", libllvm=_lib, reasons=["test: forced, unprobed"])
