"""study: how many simulations the search around each known controller runs (0: none)

Revision ID: 0005
Revises: 0004
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    # Studies made before the search existed keep working as they did: no search.
    with op.batch_alter_table("studies") as batch:
        batch.add_column(sa.Column("neighbourhood", sa.Integer(), nullable=False, server_default="0"))


def downgrade() -> None:
    with op.batch_alter_table("studies") as batch:
        batch.drop_column("neighbourhood")
