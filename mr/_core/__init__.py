"""Shared primitives with one home each: input validation (:mod:`.validation`), sparse
assembly and CSR row gathers (:mod:`.sparse`). Private to the package; every public module
imports from here instead of writing its own copy."""
