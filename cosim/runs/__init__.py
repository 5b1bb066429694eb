"""The runs side: the run loop and recorder, run folders, batches, analysis and figures."""
