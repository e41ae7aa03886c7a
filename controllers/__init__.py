"""Classical controllers for the flexible arm (feedback linearization, composite control): issue 4."""
