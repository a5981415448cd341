"""Identification of the twin as the paper did it (sections 3.1, 3.4): PMA bench, surface fits, J, B, G."""
