"""The paper checked: every printed number reproduced or its error explained (``derive check-paper``)."""
