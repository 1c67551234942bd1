"""The learning side: instruction and view encoders, edge fusion, the dynamic graph transformer, the policy."""
