"""Where the tests find the shared lab records: ../shared/data/bam-7188 beside the repository (read there, never
copied). Tests that need them skip with the reason where they are absent."""

from pathlib import Path

import pytest

BAM = Path(__file__).resolve().parents[2] / "shared" / "data" / "bam-7188"
"""The BAM series 7188 records (MIT licence; their README says what each file is)."""

needs_bam = pytest.mark.skipif(not BAM.exists(), reason=f"the BAM 7188 lab records are not at {BAM} "
                                                         "(../shared/data/bam-7188 beside the repository)")
