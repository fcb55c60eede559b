"""The virtual participant: tactical, operational and neuromuscular layers, and the population."""
