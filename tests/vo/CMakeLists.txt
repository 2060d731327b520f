# Tests for vo land here.
