"""geometry cache in a plain format, bounded; job list index

The geometry cache held pickled objects, and reading a row back with ``pickle.loads`` let
whoever can write the database run code in the API and the workers. Rows are now
``PartGeometry.to_bytes`` (npz of plain arrays and JSON). The old rows are only a cache: they
are deleted (recomputed on next use), nothing else changes. ``size_bytes`` and
``last_used_at`` bound the table (least recently used rows evicted first); the index on
``dimensionings.created_at`` serves the job list's ordered pages.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-17 07:00:00
"""
from typing import Sequence, Union

from alembic import op
import sqlalchemy as sa


revision: str = '0004'
down_revision: Union[str, None] = '0003'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    # pickled rows must never be read again; the columns below are NOT NULL, so no row may stay
    op.execute(sa.text("DELETE FROM geometry_cache"))
    with op.batch_alter_table('geometry_cache', schema=None) as batch_op:
        batch_op.add_column(sa.Column('size_bytes', sa.Integer(), nullable=False))
        batch_op.add_column(sa.Column('last_used_at', sa.DateTime(timezone=True), nullable=False))
        batch_op.create_index(batch_op.f('ix_geometry_cache_last_used_at'), ['last_used_at'], unique=False)
    with op.batch_alter_table('dimensionings', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_dimensionings_created_at'), ['created_at'], unique=False)


def downgrade() -> None:
    # the older code would unpickle these rows: they go, as on the way up
    op.execute(sa.text("DELETE FROM geometry_cache"))
    with op.batch_alter_table('dimensionings', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_dimensionings_created_at'))
    with op.batch_alter_table('geometry_cache', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_geometry_cache_last_used_at'))
        batch_op.drop_column('last_used_at')
        batch_op.drop_column('size_bytes')
