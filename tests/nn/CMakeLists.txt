# Tests for this area. (None yet.)
