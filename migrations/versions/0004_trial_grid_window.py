"""trial: the robot's phi on the grid's window, and the grid-window simulation of off-grid trials

Revision ID: 0004
Revises: 0003
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.add_column(sa.Column("phi_hw_window", sa.Float(), nullable=True))
        batch.add_column(sa.Column("grid_row", sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.drop_column("grid_row")
        batch.drop_column("phi_hw_window")
