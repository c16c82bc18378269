"""Recording and review: the MCAP file of a run, its protobuf schemas, the rerun review (live and
replayed) and headless video."""
