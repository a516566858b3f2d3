"""Reference policies (passive, skyhook, SMC, SMC+QFT) and the QFT toolkit."""
