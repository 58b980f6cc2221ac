# trep_logger configuration (every key optional). The four topics of shared/docs/interfaces.md are
# always recorded; list further trep/... topics with their IDL type here.
compression: zstd            # zstd, lz4 or none
chunk_size_bytes: 1048576    # a chunk closes at this uncompressed size...
chunk_duration_ms: 100       # ...or after this much data (and at most this long open): crash-safety bound
topics: []
#  - {name: trep/controller/base_estimate, type: trep::BaseEstimate}
