"""ejector curves and valve rules

Ejectors gain the valve rules of docs/model.md §8.4 (``switching_time_s``, ``min_hysteresis_mbar``,
``max_switching_hz``), nullable: every existing row gets NULL, the rule switched off, so the
ejectors compute as before and no stored result changes its numbers. The new table
``ejector_curve_points`` holds ejector characteristics (§8.1), empty after the upgrade: every
existing ejector keeps the constant model. Nothing is deleted on the way up; the way down drops
the table (its rows and their revisions in ``row_revisions``, which name a table that no longer
exists) and the three columns.

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-18 09:00:00
"""
from typing import Sequence, Union

from alembic import op
import sqlalchemy as sa


revision: str = '0005'
down_revision: Union[str, None] = '0004'
branch_labels: Union[str, Sequence[str], None] = None
depends_on: Union[str, Sequence[str], None] = None


def upgrade() -> None:
    with op.batch_alter_table('ejectors', schema=None) as batch_op:
        batch_op.add_column(sa.Column('switching_time_s', sa.Float(), nullable=True))
        batch_op.add_column(sa.Column('min_hysteresis_mbar', sa.Float(), nullable=True))
        batch_op.add_column(sa.Column('max_switching_hz', sa.Float(), nullable=True))
        batch_op.create_check_constraint(batch_op.f('ck_ejectors_switching_time_nonnegative'),
                                         'switching_time_s >= 0')
        batch_op.create_check_constraint(batch_op.f('ck_ejectors_hysteresis_nonnegative'),
                                         'min_hysteresis_mbar >= 0')
        batch_op.create_check_constraint(batch_op.f('ck_ejectors_switching_rate_positive'),
                                         'max_switching_hz > 0')
    op.create_table('ejector_curve_points',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('ejector_id', sa.Integer(), nullable=False),
    sa.Column('vacuum_mbar', sa.Float(), nullable=False),
    sa.Column('suction_flow_nl_min', sa.Float(), nullable=False),
    sa.Column('source', sa.Text(), nullable=False),
    sa.Column('version', sa.Integer(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), server_default=sa.text('(CURRENT_TIMESTAMP)'), nullable=False),
    sa.Column('updated_at', sa.DateTime(timezone=True), server_default=sa.text('(CURRENT_TIMESTAMP)'), nullable=False),
    sa.CheckConstraint('suction_flow_nl_min >= 0', name=op.f('ck_ejector_curve_points_flow_nonnegative')),
    sa.CheckConstraint('vacuum_mbar >= 0', name=op.f('ck_ejector_curve_points_vacuum_nonnegative')),
    sa.ForeignKeyConstraint(['ejector_id'], ['ejectors.id'], name=op.f('fk_ejector_curve_points_ejector_id_ejectors'),
                            ondelete='RESTRICT'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_ejector_curve_points')),
    sa.UniqueConstraint('ejector_id', 'vacuum_mbar', name='uq_ejector_curve_points_point')
    )


def downgrade() -> None:
    op.drop_table('ejector_curve_points')
    # the revisions of the dropped table's rows would name rows the older schema cannot hold
    op.execute(sa.text("DELETE FROM row_revisions WHERE table_name = 'ejector_curve_points'"))
    with op.batch_alter_table('ejectors', schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f('ck_ejectors_switching_rate_positive'), type_='check')
        batch_op.drop_constraint(batch_op.f('ck_ejectors_hysteresis_nonnegative'), type_='check')
        batch_op.drop_constraint(batch_op.f('ck_ejectors_switching_time_nonnegative'), type_='check')
        batch_op.drop_column('max_switching_hz')
        batch_op.drop_column('min_hysteresis_mbar')
        batch_op.drop_column('switching_time_s')
