"""The simulated physical system: drive and boom models behind one plant interface."""
