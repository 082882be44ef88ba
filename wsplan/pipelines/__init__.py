"""What runs in which order: the default wsplan pipeline and the paper's pipeline alone, with the
FindNextState attempts, the trail candidates and the run bookkeeping they share."""
