# trep_logger configuration (every key optional). The four topics of shared/docs/interfaces.md are
# always recorded; list further trep/... topics with their IDL type here.
compression: zstd            # zstd, lz4 or none
chunk_size_bytes: 1048576    # [1024, 2^30]; a chunk closes at this uncompressed size...
chunk_duration_ms: 100       # (0, 60000]; ...or after this much data (and at most this long open): crash-safety bound
# reliable: nothing is lost, a stalled logger slows the writers (lockstep needs this).
# best_effort: never holds a writer for a stall and costs ~5x less per sample; what it misses is
# counted from the writers' sequence numbers and printed at exit.
reliability: reliable
topics: []
#  - {name: trep/controller/base_estimate, type: trep::BaseEstimate}
