"""study acquisition function (log_ei | ucb)

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("studies") as batch:
        batch.add_column(sa.Column("acquisition", sa.String(length=16), nullable=False, server_default="log_ei"))


def downgrade() -> None:
    with op.batch_alter_table("studies") as batch:
        batch.drop_column("acquisition")
