"""Simulated proximity sensors on the boom: shortest distance vectors to obstacle primitives (python-fcl)."""
