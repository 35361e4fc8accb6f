"""gymlab's agents on real Gymnasium environments (`gymnasium:<id>`), stepped from a Python loop."""
