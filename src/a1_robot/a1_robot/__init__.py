"""Shared A1 robot model, joint orders, courses, wire codec and message layouts."""
