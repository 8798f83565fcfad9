"""What a run's log says: metrics (section 8), stance slip, touchdowns, the disturbance it met,
a certificate checked against it, observers replayed on it, the noise floor.
"""
