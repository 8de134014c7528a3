"""job progress stage

Dimensioning jobs gain ``progress_stage``, the stage a running job is in (geometry, placement,
grid, report; gripdb.models.jobs.JobStage), which the job resource and its event stream report.
Nullable: every existing job gets NULL (no stage recorded), which the API reports as null; a job
resumed or recalculated after the upgrade records its stages from then on. Nothing else changes;
the way down drops the column.

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-19 09:00:00
"""
from typing import Sequence, Union

from alembic import op
import sqlalchemy as sa


revision: str = '0006'
down_revision: Union[str, None] = '0005'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    with op.batch_alter_table('dimensionings', schema=None) as batch_op:
        batch_op.add_column(sa.Column('progress_stage', sa.String(length=16), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('dimensionings', schema=None) as batch_op:
        batch_op.drop_column('progress_stage')
