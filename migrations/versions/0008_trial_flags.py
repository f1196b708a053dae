"""trial: flags (a result that passed the physical rules but looks unlike any simulated gait) and the exclusion
from the model (an operator's, or the server's hold on a flagged result)

Revision ID: 0008
Revises: 0007
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0008"
down_revision = "0007"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.add_column(sa.Column("flags", sa.JSON(), nullable=False, server_default="[]"))
        batch.add_column(sa.Column("excluded", sa.Boolean(), nullable=False, server_default=sa.false()))
        batch.add_column(sa.Column("exclusion_reason", sa.Text(), nullable=True))
        batch.add_column(sa.Column("exclusion_by", sa.String(length=200), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("trials") as batch:
        batch.drop_column("exclusion_by")
        batch.drop_column("exclusion_reason")
        batch.drop_column("excluded")
        batch.drop_column("flags")
