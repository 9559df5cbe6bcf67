"""Converters from other planners' output to a walk document (`safemotion.plan/1`, `certify.schedule`)."""
