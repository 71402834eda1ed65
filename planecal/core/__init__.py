"""The basics every layer of planecal may import; they import nothing of planecal above them.

The exception hierarchy (`planecal.core.errors`), atomic file writes (`atomic`), the BLAS thread
limit (`blas`), the one JSON encoder, input hash and file digest (`jsonio`), the machine line of
benchmarks (`machine`), the cache location (`paths`) and the declarative bounds of configuration
fields (`settings`).
"""
